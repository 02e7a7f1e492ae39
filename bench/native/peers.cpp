// Mimic's own search structures beside the plain or library way of doing the same job, on the
// same input in the same process, so that each keeps its place only while it is faster:
//   - closest points on a triangle mesh: TriangleBvh (its own SIMD BVH) against Embree's point
//     query (rtcPointQuery with an exact point-triangle callback) on the Embree scene of the same
//     mesh that TriangleBvh builds for its rays (src/embree_scene.h);
//   - boundary edges: find_boundary (a hash sum that rules out inner vertices, then an exact
//     count near the rest) against a plain sort of every undirected edge.
// Input: raw little-endian arrays that bench/speed.py writes (the scan's float64 vertices and
// int32 triangles, and float64 query points). Output: one JSON object on stdout.
#include <embree3/rtcore.h>
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "embree_scene.h"
#include "mimic/distance_point_triangle.h"
#include "mimic/mesh_boundary.h"
#include "mimic/triangle_bvh.h"

namespace {

using mimic::Points;
using mimic::Triangles;

template <typename T>
std::vector<T> read_raw(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("cannot read " + path);
  const auto bytes = static_cast<size_t>(in.tellg());
  std::vector<T> v(bytes / sizeof(T));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
  return v;
}

template <typename F>
double median_ms(F&& f, int runs) {
  std::vector<double> t;
  f();  // warm-up
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Embree's closest-point query: the library walks its BVH over the boxes that meet the query's
// sphere and calls this for every triangle there; the exact distance is ours, in double.
struct EmbreeQuery {
  const Points* vertices;
  const Triangles* triangles;
  Eigen::Vector3d q;
  double best_d2;
  int best;
};

// A radius for Embree's float traversal that cannot cut off a point at distance r from q: wider
// by more than float's rounding of the query's coordinates and of the boxes around it.
float widened(double r, const Eigen::Vector3d& q) {
  return static_cast<float>(r + 1e-5 * (q.cwiseAbs().maxCoeff() + r) + 1e-6);
}

bool embree_triangle(RTCPointQueryFunctionArguments* args) {
  auto* data = static_cast<EmbreeQuery*>(args->userPtr);
  const auto f = static_cast<Eigen::Index>(args->primID);
  const Points& v = *data->vertices;
  const Triangles& t = *data->triangles;
  const Eigen::Vector3d a = v.row(t(f, 0)), b = v.row(t(f, 1)), c = v.row(t(f, 2));
  const Eigen::Vector3d w = mimic::closest_point_on_triangle(data->q, a, b, c);
  const double d2 = (w[0] * a + w[1] * b + w[2] * c - data->q).squaredNorm();
  if (d2 >= data->best_d2) return false;
  data->best_d2 = d2;
  data->best = static_cast<int>(f);
  // The sphere shrinks to the best distance so far.
  args->query->radius = widened(std::sqrt(d2), data->q);
  return true;
}

struct EmbreeScene {
  RTCScene scene = nullptr;
  ~EmbreeScene() {
    if (scene) rtcReleaseScene(scene);
  }
  // The core's own scene of the mesh, on the core's device: the same build TriangleBvh's rays use.
  void build(const Points& vertices, const Triangles& triangles) {
    if (scene) rtcReleaseScene(scene);
    scene =
        mimic::detail::embree_triangle_scene(mimic::detail::embree_device(), vertices, triangles);
  }
  Eigen::VectorXd distances(const Points& vertices, const Triangles& triangles,
                            const Points& queries, const Eigen::VectorXd& hints) const {
    Eigen::VectorXd d(queries.rows());
#pragma omp parallel for schedule(dynamic, 256)
    for (Eigen::Index i = 0; i < queries.rows(); ++i) {
      EmbreeQuery data{&vertices, &triangles, queries.row(i).transpose(),
                       std::numeric_limits<double>::infinity(), -1};
      RTCPointQuery query;
      query.x = static_cast<float>(data.q[0]);
      query.y = static_cast<float>(data.q[1]);
      query.z = static_cast<float>(data.q[2]);
      query.time = 0.0f;
      query.radius =
          hints.size() ? widened(hints[i], data.q) : std::numeric_limits<float>::infinity();
      RTCPointQueryContext context;
      rtcInitPointQueryContext(&context);
      rtcPointQuery(scene, &query, &context, embree_triangle, &data);
      d[i] = data.best >= 0 ? std::sqrt(data.best_d2) : std::numeric_limits<double>::quiet_NaN();
    }
    return d;
  }
};

// The plain way to find boundary edges: every undirected edge as (smaller, larger, half-edge),
// sorted, and an edge that appears once is a boundary.
void boundary_by_sorting(Eigen::Index num_vertices, const Triangles& triangles,
                         std::vector<unsigned char>& edge_bits,
                         std::vector<bool>& boundary_vertices) {
  const Eigen::Index nf = triangles.rows();
  std::vector<std::uint64_t> edges(static_cast<size_t>(3 * nf));
  std::vector<int> id(edges.size());
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(triangles(f, k));
      const auto b = static_cast<std::uint64_t>(triangles(f, (k + 1) % 3));
      edges[static_cast<size_t>(3 * f + k)] = std::min(a, b) << 32 | std::max(a, b);
    }
  }
  std::vector<int> order(edges.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int x, int y) { return edges[x] < edges[y]; });
  edge_bits.assign(static_cast<size_t>(nf), 0);
  boundary_vertices.assign(static_cast<size_t>(num_vertices), false);
  for (size_t i = 0; i < order.size();) {
    size_t j = i + 1;
    while (j < order.size() && edges[order[j]] == edges[order[i]]) ++j;
    if (j - i == 1) {
      const int f = order[i] / 3, k = order[i] % 3;
      edge_bits[static_cast<size_t>(f)] |= static_cast<unsigned char>(1u << k);
      boundary_vertices[static_cast<size_t>(triangles(f, k))] = true;
      boundary_vertices[static_cast<size_t>(triangles(f, (k + 1) % 3))] = true;
    }
    i = j;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s VERTICES.f64 TRIANGLES.i32 QUERIES.f64 RUNS\n", argv[0]);
    return 2;
  }
  const std::vector<double> vraw = read_raw<double>(argv[1]);
  const std::vector<int> fraw = read_raw<int>(argv[2]);
  const std::vector<double> qraw = read_raw<double>(argv[3]);
  const int runs = std::stoi(argv[4]);
  const Points vertices = Eigen::Map<const Points>(vraw.data(), vraw.size() / 3, 3);
  const Triangles triangles = Eigen::Map<const Triangles>(fraw.data(), fraw.size() / 3, 3);
  const Points queries = Eigen::Map<const Points>(qraw.data(), qraw.size() / 3, 3);

  // Closest points: cold (no hint) and with the hints a fit gives (each query's distance found
  // before, as the snap after a dense fit has).
  Eigen::VectorXd ours_d, embree_d, embree_hinted_d;
  // TriangleBvh's constructor also finds the boundary and the vertex normals, which Embree's
  // scene does not: timed on its own, so that the trees' builds compare alike.
  const double ours_setup = median_ms([&] { mimic::TriangleBvh(vertices, triangles); }, runs);
  const double ours_build =
      median_ms([&] { mimic::TriangleBvh(vertices, triangles).prepare(true, false); }, runs) -
      ours_setup;
  mimic::TriangleBvh bvh(vertices, triangles);
  bvh.prepare(true, false);
  const double ours_query = median_ms([&] { ours_d = bvh.closest_points(queries).distance; }, runs);
  const Eigen::VectorXd hints = ours_d;
  const double ours_hinted = median_ms(
      [&] { bvh.closest_points(queries, std::numeric_limits<double>::infinity(), hints); }, runs);
  EmbreeScene embree;
  const double embree_build = median_ms([&] { embree.build(vertices, triangles); }, runs);
  const double embree_query = median_ms(
      [&] { embree_d = embree.distances(vertices, triangles, queries, Eigen::VectorXd()); }, runs);
  const double embree_hinted = median_ms(
      [&] { embree_hinted_d = embree.distances(vertices, triangles, queries, hints); }, runs);
  const double disagree = std::max((ours_d - embree_d).cwiseAbs().maxCoeff(),
                                   (ours_d - embree_hinted_d).cwiseAbs().maxCoeff());

  // Boundaries: the same bits either way.
  std::vector<unsigned char> bits_hash, bits_sort;
  std::vector<bool> vb_hash, vb_sort;
  const double hash_ms = median_ms(
      [&] { mimic::find_boundary(vertices.rows(), triangles, bits_hash, vb_hash); }, runs);
  const double sort_ms =
      median_ms([&] { boundary_by_sorting(vertices.rows(), triangles, bits_sort, vb_sort); }, runs);
  const bool same_boundary = bits_hash == bits_sort && vb_hash == vb_sort;

  std::printf(
      "{\"threads\": %d, \"runs\": %d, \"triangles\": %td, \"queries\": %td,\n"
      " \"ours_setup_ms\": %.3f, \"ours_build_ms\": %.3f, \"ours_query_ms\": %.3f,\n"
      " \"ours_hinted_ms\": %.3f,\n"
      " \"embree_build_ms\": %.3f, \"embree_query_ms\": %.3f, \"embree_hinted_ms\": %.3f,\n"
      " \"max_distance_disagreement\": %.3g,\n"
      " \"boundary_hash_ms\": %.3f, \"boundary_sort_ms\": %.3f, \"same_boundary\": %s}\n",
      omp_get_max_threads(), runs, triangles.rows(), queries.rows(), ours_setup, ours_build,
      ours_query, ours_hinted, embree_build, embree_query, embree_hinted, disagree, hash_ms,
      sort_ms, same_boundary ? "true" : "false");
  return 0;
}
