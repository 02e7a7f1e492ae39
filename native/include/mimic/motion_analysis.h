#pragma once
/// @file motion_analysis.h
/// The analysis of motion vectors of the thesis's chapter 4: each vector projected on the front
/// plane (x, y) and the side plane (z, y), its orientation, its absolute, vertical and
/// horizontal lengths (eq. 4.1), its quadrant with the thesis's 3° overlap (4.3.1), and the
/// statistics of a region of the face (quadrant shares, an orientation histogram, length
/// percentiles), plus the symmetry of a left and a right region.
///
/// Motion is given in the template's axes (mm, +Y up, face toward +Z): on the front plane the
/// horizontal axis is x, on the side plane it is z, and the vertical axis is y on both.

#include <Eigen/Core>
#include <array>
#include <string>

#include "mimic/types.h"

namespace mimic {

struct MotionAnalysisOptions {
  /// In-plane motion shorter than this (mm) is "still": it has no orientation and no quadrant.
  double min_motion_mm = 0.5;
  /// Each quadrant's bounds widened by this much (degrees), so that a vector within it of an
  /// axis counts in both quadrants beside it.
  double quadrant_overlap_deg = 3.0;

  /// @throws InvalidInput unless min_motion_mm >= 0 and 0 <= quadrant_overlap_deg < 45.
  void check(const std::string& where) const;
};

/// The per-vertex quantities on one plane.
struct PlaneMotion {
  Eigen::VectorXd horizontal;         ///< #V signed horizontal component (x front, z side), mm
  Eigen::VectorXd vertical;           ///< #V signed vertical component (y), mm
  Eigen::VectorXd length_absolute;    ///< #V in-plane length, mm
  Eigen::VectorXd length_vertical;    ///< #V |vertical|, mm
  Eigen::VectorXd length_horizontal;  ///< #V |horizontal|, mm
  Eigen::VectorXd orientation_deg;    ///< #V atan2(vertical, horizontal) in [0, 360); NaN if still
  /// #V the quadrant the vector lies in by its signs: 1 (h >= 0, v >= 0), 2 (h < 0, v >= 0),
  /// 3 (h < 0, v < 0), 4 (h >= 0, v < 0); 0 if still.
  Eigen::VectorXi quadrant;
  /// #V bit q-1 set for every quadrant q the vector counts in with the overlap; 0 if still.
  Eigen::VectorXi quadrant_bits;
};

struct MotionAnalysis {
  PlaneMotion front;          ///< the (x, y) plane
  PlaneMotion side;           ///< the (z, y) plane
  Eigen::VectorXd length_3d;  ///< #V |motion|, mm
  MotionAnalysisOptions options;
};

/// Per-vertex quantities of motion vectors.
/// @param[in] motion  #V by 3 motion vectors in the template's axes, mm
/// @pre motion is finite
/// @throws InvalidInput on non-finite motion or bad options
MotionAnalysis analyse_motion(const PointsRef& motion, const MotionAnalysisOptions& options = {});

/// Mean, median and 95th percentile (linear interpolation between order statistics, as NumPy's
/// default) of a set of lengths; all 0 for an empty set.
struct LengthStatistics {
  double mean = 0.0;
  double median = 0.0;
  double p95 = 0.0;
};

struct PlaneStatistics {
  /// Q1, Q2, Q3, Q4 and still, as fractions of the region's vertices. A moving vertex counts
  /// once in each quadrant it lies in with the overlap, so the five can add up to over 1.
  std::array<double, 5> quadrants{};
  /// Fractions of the region's moving vertices whose orientation lies in [30k, 30k + 30)°.
  std::array<double, 12> orientation_histogram{};
  LengthStatistics absolute, vertical, horizontal;  ///< over every vertex of the region
};

struct RegionStatistics {
  Eigen::Index vertices = 0;
  PlaneStatistics front, side;
  LengthStatistics motion_3d;
};

/// The statistics of one region.
/// @param[in] analysis  from analyse_motion
/// @param[in] region    #V flags
/// @throws InvalidInput unless the region has one flag per vertex
RegionStatistics region_statistics(const MotionAnalysis& analysis, const Mask& region);

/// The symmetry of motion between a left region and its mirror image:
/// 1 - mean_i |MV_i - M MV_p(i)| / mean_i (|MV_i| + |MV_p(i)|) / 2 over the left vertices i,
/// with p the mirror map and M the mirror in x. 1 is a perfectly symmetric motion, 0 one whose
/// sides differ as much as they move; 1 where neither side moves at all.
/// @param[in] motion  #V by 3 motion vectors in the template's axes
/// @param[in] mirror  #V the mirror partner of each vertex
/// @param[in] left    #V flags of the left region
/// @throws InvalidInput on mismatched sizes, a partner outside [0, #V), or an empty region
double motion_symmetry(const PointsRef& motion, const Eigen::VectorXi& mirror, const Mask& left);

}  // namespace mimic
