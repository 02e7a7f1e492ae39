#pragma once
/// @file smoothing.h
/// Mesh smoothing restricted to a vertex mask (thesis 3.1.4 and 3.2.3): the uniform Laplacian
/// of eq. 3.12, Taubin's λ|μ smoothing that does not shrink, and border smoothing where a
/// fitted face meets the untouched generic head.

#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// v ← v + factor · (mean of the 1-ring − v), eq. 3.12, for the vertices in `mask` (all when
/// empty), `iterations` times. Each pass reads the previous pass's positions (Jacobi).
/// @param[in] vertices  #V by 3
/// @param[in] factor    0.5 in the thesis; 1 replaces a vertex by its neighbours' mean
/// @param[in] mask      #V flags or empty
Points laplacian_smooth(const PointsRef& vertices, const MeshTopology& topology, double factor,
                        int iterations, const Mask& mask = Mask());

/// Taubin smoothing: alternating passes with factor λ > 0 and μ < −λ, which remove noise
/// without the shrinking of plain Laplacian smoothing. One iteration is one λ and one μ pass.
Points taubin_smooth(const PointsRef& vertices, const MeshTopology& topology, double lambda,
                     double mu, int iterations, const Mask& mask = Mask());

/// The vertices where `region` meets the rest: those of the region with a neighbour outside it
/// and those outside with a neighbour in it, grown by `width` − 1 further rings.
Mask border_ring(const MeshTopology& topology, const Mask& region, int width = 1);

/// Border smoothing (thesis 3.1.4): the vertices of the border ring of `region` replaced by the
/// mean of their 1-ring, `passes` times (two in the thesis).
Points border_smooth(const PointsRef& vertices, const MeshTopology& topology, const Mask& region,
                     int passes = 2, int width = 1);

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

namespace mimic {

struct UnfoldResult {
  Points vertices;  ///< #V by 3
  Mask moved;       ///< vertices whose displacement was smoothed
  Eigen::Index folded_before = 0;
  Eigen::Index folded_after = 0;
};

/// Removes folds: triangles whose normal turned by more than 90° from the reference shape (the
/// template). Round r takes the vertices of folded triangles and r rings around them, and gives
/// each connected part a similarity copy of the reference fitted to the ring around it (a copy
/// of an unfolded reference cannot fold inside). It stops when nothing is folded or after
/// `max_rounds` rounds, keeping the state with the fewest folds, so that it changes only the few
/// vertices around a fold (a mouth corner, an eyelid rim). Folds a copy cannot take out (slivers
/// of the reference beside a hole, which the copy's seam turns over) then get a displacement from
/// the reference that is harmonic over them and r rings around, r = 1 .. `max_rounds`; and a
/// sliver that any smooth change turns over has single vertices moved to their ring's mean plus
/// the reference's offset from its own ring's mean, each move kept when it folds fewer of that
/// vertex's triangles.
UnfoldResult unfold(const PointsRef& vertices, const PointsRef& reference,
                    const MeshTopology& topology, int max_rounds = 4);

/// `after` (a head snapped onto a scan), except around the triangles it folds against
/// `reference` that `before` (the head before the snap) does not: there it goes back to
/// `before`, fully on the folds and fading out linearly over the rings around them, `rings`
/// more each round (up to `rounds`), so that a seam the blend leaves folded moves out to where
/// the two differ less. Where a scan's surface creases (a big smile's mouth corner) or ends (an
/// eyelid rim at the eye's hole), the snaps of neighbouring vertices can cross.
/// @param[in] before, after, reference  #V by 3 each
Points keep_unfolded_at_folds(const PointsRef& before, const PointsRef& after,
                              const PointsRef& reference, const MeshTopology& topology,
                              int rings = 2, int rounds = 4);

}  // namespace mimic
