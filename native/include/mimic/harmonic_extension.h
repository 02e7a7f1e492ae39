#pragma once
/// @file harmonic_extension.h
/// Harmonic interpolation of a field over a band of vertices from the values around it.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// Harmonic extension over a band of vertices: the values of the band's vertices replaced by
/// the harmonic interpolation (uniform Laplacian) of all the others, which are kept. Used to let
/// a field (an expression's motion) die out smoothly beyond the region where it is given: set
/// it to zero past the band. Applying it twice gives the same as once. The band's system is
/// factorised here, once.
class HarmonicExtension {
 public:
  /// @param[in] band  #V flags; every part of it must touch a vertex outside it
  /// @throws InvalidInput for a size mismatch or a band part with nothing to interpolate from
  HarmonicExtension(const MeshTopology& topology, const Mask& band);
  ~HarmonicExtension();
  HarmonicExtension(const HarmonicExtension&) = delete;
  HarmonicExtension& operator=(const HarmonicExtension&) = delete;

  /// @param[in] values  #V by k
  Eigen::MatrixXd apply(const Eigen::Ref<const Eigen::MatrixXd>& values) const;

  const Mask& band() const { return band_; }

 private:
  struct Factor;
  Mask band_;
  std::vector<int> unknowns_;        // band vertex per unknown
  Eigen::SparseMatrix<double> rhs_;  // unknowns by #V: minus the Laplacian's off-band columns
  std::unique_ptr<Factor> factor_;
};

}  // namespace mimic
