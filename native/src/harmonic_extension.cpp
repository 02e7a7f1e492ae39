#include "mimic/harmonic_extension.h"

#include <Eigen/SparseCholesky>
#include <string>
#include <vector>

#include "mimic/errors.h"

namespace mimic {

struct HarmonicExtension::Factor {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

HarmonicExtension::HarmonicExtension(const MeshTopology& topology, const Mask& band)
    : band_(band), factor_(std::make_unique<Factor>()) {
  const std::string where = "HarmonicExtension";
  const Eigen::Index n = topology.num_vertices();
  detail::require_one_per_vertex(band_, n, where, "band");
  std::vector<int> index(static_cast<size_t>(n), -1);
  for (Eigen::Index v = 0; v < n; ++v) {
    if (band_[v]) {
      index[static_cast<size_t>(v)] = static_cast<int>(unknowns_.size());
      unknowns_.push_back(static_cast<int>(v));
    }
  }
  const auto m = static_cast<Eigen::Index>(unknowns_.size());
  // Each band vertex is the mean of its ring: degree · x_v − Σ x_in band = Σ x_fixed.
  std::vector<Eigen::Triplet<double>> a, b;
  const auto& nb = topology.neighbour_indices();
  for (Eigen::Index i = 0; i < m; ++i) {
    const int v = unknowns_[static_cast<size_t>(i)];
    const int degree = topology.ring_end(v) - topology.ring_begin(v);
    a.emplace_back(static_cast<int>(i), static_cast<int>(i), static_cast<double>(degree));
    for (int k = topology.ring_begin(v); k < topology.ring_end(v); ++k) {
      const int u = nb[static_cast<size_t>(k)];
      const int j = index[static_cast<size_t>(u)];
      if (j >= 0) {
        a.emplace_back(static_cast<int>(i), j, -1.0);
      } else {
        b.emplace_back(static_cast<int>(i), u, 1.0);
      }
    }
  }
  Eigen::SparseMatrix<double> lhs(m, m);
  lhs.setFromTriplets(a.begin(), a.end());
  rhs_.resize(m, n);
  rhs_.setFromTriplets(b.begin(), b.end());
  if (m == 0) return;
  factor_->ldlt.compute(lhs);
  if (factor_->ldlt.info() != Eigen::Success || !(factor_->ldlt.vectorD().array() > 0.0).all()) {
    throw InvalidInput(where +
                       ": a part of the band touches nothing outside it, so there is "
                       "nothing to interpolate it from");
  }
}

HarmonicExtension::~HarmonicExtension() = default;

Eigen::MatrixXd HarmonicExtension::apply(const Eigen::Ref<const Eigen::MatrixXd>& values) const {
  const std::string where = "HarmonicExtension::apply";
  if (values.rows() != band_.size()) {
    throw InvalidInput(where + ": " + std::to_string(values.rows()) + " rows for a mesh of " +
                       std::to_string(band_.size()) + " vertices");
  }
  detail::require_finite(values, where, "values");
  Eigen::MatrixXd out = values;
  if (unknowns_.empty()) return out;
  const Eigen::MatrixXd x = factor_->ldlt.solve(rhs_ * values);
  for (size_t i = 0; i < unknowns_.size(); ++i)
    out.row(unknowns_[i]) = x.row(static_cast<Eigen::Index>(i));
  return out;
}

}  // namespace mimic
