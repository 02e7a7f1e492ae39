#include "mimic/snap_to_surface.h"

#include <string>
#include <vector>

#include "mimic/errors.h"
#include "mimic/normals.h"
#include "mimic/projection.h"
#include "mimic/region_distance.h"

namespace mimic {

namespace {

// Jacobi averaging of the displacement into the unmatched vertices, `passes` times: each takes
// the mean of its neighbours' displacements, the matched ones held. Only the unmatched vertices
// within `passes` rings of a match can change (the rest stay at zero). Each of those sums its
// held neighbours once, as that sum never changes, and keeps a list of its free ones.
void diffuse_into_unmatched(const MeshTopology& topology, const Mask& matched, int passes,
                            Points& delta) {
  if (passes == 0) return;
  const Eigen::Index n = delta.rows();
  const Eigen::VectorXi rings = rings_from_region(topology, matched, passes);
  std::vector<int> slot(static_cast<size_t>(n), -1);
  std::vector<Eigen::Index> free;
  for (Eigen::Index v = 0; v < n; ++v) {
    if (!matched[v] && rings[v] <= passes && topology.ring_begin(v) != topology.ring_end(v)) {
      slot[static_cast<size_t>(v)] = static_cast<int>(free.size());
      free.push_back(v);
    }
  }
  if (free.empty()) return;
  const auto m = static_cast<Eigen::Index>(free.size());
  const auto& nb = topology.neighbour_indices();
  Points fixed = Points::Zero(m, 3);  // sum over matched neighbours
  Eigen::VectorXd inverse_degree(m);
  std::vector<int> begin(static_cast<size_t>(m) + 1, 0), links;
  for (Eigen::Index k = 0; k < m; ++k) {
    const Eigen::Index v = free[static_cast<size_t>(k)];
    const int b = topology.ring_begin(v), e = topology.ring_end(v);
    for (int j = b; j < e; ++j) {
      const int u = nb[static_cast<size_t>(j)];
      if (slot[static_cast<size_t>(u)] >= 0) {
        links.push_back(slot[static_cast<size_t>(u)]);
      } else {
        fixed.row(k) += delta.row(u);  // matched, or out of reach and zero
      }
    }
    begin[static_cast<size_t>(k) + 1] = static_cast<int>(links.size());
    inverse_degree[k] = 1.0 / static_cast<double>(e - b);
  }
  Points current = Points::Zero(m, 3), next(m, 3);
  for (int pass = 0; pass < passes; ++pass) {
#pragma omp parallel for schedule(static)
    for (Eigen::Index k = 0; k < m; ++k) {
      Eigen::RowVector3d sum = fixed.row(k);
      for (int j = begin[static_cast<size_t>(k)]; j < begin[static_cast<size_t>(k) + 1]; ++j) {
        sum += current.row(links[static_cast<size_t>(j)]);
      }
      next.row(k) = sum * inverse_degree[k];
    }
    current.swap(next);
  }
  for (Eigen::Index k = 0; k < m; ++k) delta.row(free[static_cast<size_t>(k)]) = current.row(k);
}

}  // namespace

SnapResult snap_to_surface(const PointsRef& vertices, const MeshTopology& topology,
                           const TriangleBvh& scan, double orientation,
                           const RejectionOptions& rejection, const Mask& candidates,
                           int diffusion_passes) {
  const std::string where = __func__;
  const Eigen::Index n = vertices.rows();
  detail::require_topology_rows(n, topology, where);
  detail::require_iterations(diffusion_passes, where, "diffusion_passes");
  if (candidates.size() != 0 && candidates.size() != n) {
    throw InvalidInput(where + ": " + std::to_string(candidates.size()) + " candidate flags for " +
                       std::to_string(n) + " vertices");
  }
  const Points normals = vertex_normals(vertices, topology.triangles());
  const SurfaceHits hits = closest_points_of(scan, vertices, candidates, rejection.max_distance);
  SnapResult out;
  out.rejection = reject_matches(hits, normals, orientation, rejection, candidates);
  out.matched = out.rejection.accepted;
  Points delta(n, 3);
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!out.matched[i]) {
      delta.row(i).setZero();
      continue;
    }
    const Eigen::RowVector3d nn = hits.normals.row(i);
    delta.row(i) = (hits.points.row(i) - vertices.row(i)).dot(nn) * nn;
  }
  diffuse_into_unmatched(topology, out.matched, diffusion_passes, delta);
  out.vertices = vertices + delta;
  return out;
}

}  // namespace mimic
