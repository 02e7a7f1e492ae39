#include "mimic/loop_subdivision.h"

#include <opensubdiv/far/error.h>
#include <opensubdiv/far/stencilTable.h>
#include <opensubdiv/far/stencilTableFactory.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "mimic/errors.h"

namespace mimic {

namespace {

namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;

// OpenSubdiv reports through a global C callback; keep the last message of this thread so that a
// failed Create() can be turned into an exception that says why.
thread_local std::string osd_last_error;

void osd_error_callback(Far::ErrorType, const char* message) {
  osd_last_error = message ? message : "unknown OpenSubdiv error";
}

void osd_warning_callback(const char*) {}

void install_osd_callbacks() {
  static std::once_flag once;
  std::call_once(once, [] {
    Far::SetErrorCallback(osd_error_callback);
    Far::SetWarningCallback(osd_warning_callback);
  });
}

using SparseRows = Eigen::SparseMatrix<double, Eigen::RowMajor>;

SparseRows to_sparse(const Far::StencilTableReal<double>& table, Eigen::Index num_control) {
  const auto& sizes = table.GetSizes();
  const auto& offsets = table.GetOffsets();
  const auto& indices = table.GetControlIndices();
  const auto& weights = table.GetWeights();
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(indices.size());
  for (size_t s = 0; s < sizes.size(); ++s) {
    for (int k = 0; k < sizes[s]; ++k) {
      const size_t at = static_cast<size_t>(offsets[s]) + static_cast<size_t>(k);
      entries.emplace_back(static_cast<int>(s), indices[at], weights[at]);
    }
  }
  SparseRows m(static_cast<Eigen::Index>(sizes.size()), num_control);
  m.setFromTriplets(entries.begin(), entries.end());
  return m;
}

}  // namespace

LoopSubdivision::LoopSubdivision(Eigen::Index num_vertices, const Eigen::Ref<const Faces>& faces,
                                 int level)
    : level_(level) {
  const std::string where = "LoopSubdivision";
  if (level < 0 || level > 3) {
    throw InvalidInput(where + ": level must be 0, 1, 2 or 3, got " + std::to_string(level));
  }
  if (faces.cols() != 3) {
    throw InvalidInput(where + ": Loop subdivision needs triangles (#F by 3), got faces with " +
                       std::to_string(faces.cols()) + " corners; triangulate the mesh first");
  }
  if (num_vertices > 0) detail::require_vertex_count(num_vertices, where);
  if (num_vertices <= 0 || faces.rows() == 0) {
    throw InvalidInput(where + ": the mesh is empty (" + std::to_string(num_vertices) +
                       " vertices, " + std::to_string(faces.rows()) + " faces)");
  }
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int a = faces(f, 0), b = faces(f, 1), c = faces(f, 2);
    if (a < 0 || b < 0 || c < 0 || a >= num_vertices || b >= num_vertices || c >= num_vertices) {
      throw InvalidInput(where + ": face " + std::to_string(f) +
                         " has a vertex index outside [0, " + std::to_string(num_vertices) + ")");
    }
    if (a == b || b == c || c == a) {
      throw InvalidInput(where + ": face " + std::to_string(f) +
                         " is degenerate (a vertex repeats)");
    }
  }
  const Eigen::Index n = num_vertices;
  if (level == 0) {
    vertex_stencils_.resize(n, n);
    vertex_stencils_.setIdentity();
    linear_stencils_ = vertex_stencils_;
    refined_faces_ = faces;
    return;
  }

  install_osd_callbacks();
  osd_last_error.clear();
  const std::vector<int> corners(static_cast<size_t>(faces.rows()), 3);
  const Triangles tris = faces;  // contiguous copy for OpenSubdiv's flat index array
  Far::TopologyDescriptor desc;
  desc.numVertices = static_cast<int>(n);
  desc.numFaces = static_cast<int>(faces.rows());
  desc.numVertsPerFace = corners.data();
  desc.vertIndicesPerFace = tris.data();

  Sdc::Options sdc;
  sdc.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
  using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  std::unique_ptr<Far::TopologyRefiner> refiner(
      Factory::Create(desc, Factory::Options(Sdc::SCHEME_LOOP, sdc)));
  if (!refiner) {
    throw InvalidInput(where + ": OpenSubdiv refused the topology: " +
                       (osd_last_error.empty() ? std::string("no reason given") : osd_last_error));
  }
  Far::TopologyRefiner::UniformOptions uniform(level);
  uniform.fullTopologyInLastLevel = true;
  refiner->RefineUniform(uniform);

  using StencilFactory = Far::StencilTableFactoryReal<double>;
  StencilFactory::Options options;
  options.generateIntermediateLevels = false;
  options.generateOffsets = true;
  for (auto mode : {StencilFactory::INTERPOLATE_VERTEX, StencilFactory::INTERPOLATE_VARYING}) {
    options.interpolationMode = mode;
    std::unique_ptr<const Far::StencilTableReal<double>> table(
        StencilFactory::Create(*refiner, options));
    if (!table) {
      throw InvalidInput(
          where + ": OpenSubdiv could not build the stencil table: " +
          (osd_last_error.empty() ? std::string("no reason given") : osd_last_error));
    }
    (mode == StencilFactory::INTERPOLATE_VERTEX ? vertex_stencils_ : linear_stencils_) =
        to_sparse(*table, n);
  }

  const Far::TopologyLevel& last = refiner->GetLevel(level);
  refined_faces_.resize(last.GetNumFaces(), 3);
  for (int f = 0; f < last.GetNumFaces(); ++f) {
    const auto v = last.GetFaceVertices(f);
    refined_faces_.row(f) << v[0], v[1], v[2];
  }
}

Points LoopSubdivision::refine(const PointsRef& vertices) const {
  const std::string where = "LoopSubdivision::refine";
  if (vertices.rows() != num_control_vertices()) {
    throw InvalidInput(where + ": expected " + std::to_string(num_control_vertices()) +
                       " vertices (the template's), got " + std::to_string(vertices.rows()));
  }
  detail::require_finite(vertices, where, "vertices");
  Points out = vertex_stencils_ * vertices;
  return out;
}

Attributes LoopSubdivision::refine_linear(const Eigen::Ref<const Attributes>& values) const {
  const std::string where = "LoopSubdivision::refine_linear";
  if (values.rows() != num_control_vertices()) {
    throw InvalidInput(where + ": expected " + std::to_string(num_control_vertices()) +
                       " rows (one per template vertex), got " + std::to_string(values.rows()));
  }
  detail::require_finite(values, where, "values");
  Attributes out = linear_stencils_ * values;
  return out;
}

}  // namespace mimic
