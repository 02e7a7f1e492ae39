#pragma once
/// @file fold_repair.h
/// Folds of a fitted head, counted against the template and taken out: triangles turned over by
/// a fit or a snap, and the two repairs that remove them while moving as little as they can.

#include <Eigen/Core>

#include "mimic/mesh_topology.h"
#include "mimic/types.h"

namespace mimic {

/// Triangles whose normal turned by more than 90° between `reference` and `deformed` (same
/// topology): the fold count of a fit. Degenerate triangles in either count as flipped.
Eigen::Index count_flipped_triangles(const PointsRef& reference, const PointsRef& deformed,
                                     const TrianglesRef& triangles);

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
///
/// With `keep_motion`, for a head that is the reference in motion (an expression of the person's
/// own neutral), the least change comes first: each corner of a folded triangle may also go where
/// the reference's triangle puts it over the triangle's other edge as that edge now lies, a move
/// the size of the triangle; then the folds those moves leave are opened by open_folds (below);
/// then the harmonic displacement for the folds that are left; and
/// the copies only for what is left after that (then the single-vertex moves again). A copy of the
/// reference's shape undoes the motion around a fold (a smile's mouth corner put back as it was at
/// rest), and a displacement made harmonic over a band loses what is largest inside it (the
/// mouth corner is where a smile moves most), while most folds of a head in motion are slivers
/// that a small crossing motion turned over.
UnfoldResult unfold(const PointsRef& vertices, const PointsRef& reference,
                    const MeshTopology& topology, int max_rounds = 4, bool keep_motion = false);

/// Rounds of open_folds that unfold(keep_motion) allows: each round moves the held corners a
/// little, and a tangle of many folds where a scan creases needs many rounds.
inline constexpr int kOpenFoldsRounds = 5000;

/// The least change that opens the folds of `vertices` against `reference`: each triangle
/// turned over is held to a signed area, along its normal at rest, of at least a tenth of its
/// area at rest, and each round moves the corners of the held triangles below that by the
/// shortest step that meets it (along the gradient, which lies in the triangle's plane at rest,
/// so corners slide over the surface), each vertex by the mean of its triangles' steps. A
/// triangle a step turns over is held from then on. It stops when nothing is folded or after
/// `rounds` rounds; only corners of held triangles move. unfold(keep_motion) runs it after the
/// single-corner moves: a cluster of folds where a scan creases (a smile's mouth corner) opens
/// by moving its own corners, most of them by a fraction of a millimetre, where a band made
/// smooth or a copy of the reference would move the motion of hundreds of vertices around it.
UnfoldResult open_folds(const PointsRef& vertices, const PointsRef& reference,
                        const MeshTopology& topology, int rounds = kOpenFoldsRounds);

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
