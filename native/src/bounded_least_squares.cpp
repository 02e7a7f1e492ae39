#include "mimic/bounded_least_squares.h"

#include <Eigen/Cholesky>
#include <string>
#include <vector>

#include "mimic/errors.h"
#include "mimic/types.h"

namespace mimic {

Eigen::VectorXd bounded_least_squares(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                      const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  const std::string where = __func__;
  const Eigen::Index k = g.size();
  if (h.rows() != k || h.cols() != k) throw InvalidInput(where + ": H must be K by K for K = |g|");
  detail::require_size(lower.size(), k, where, "lower");
  detail::require_size(upper.size(), k, where, "upper");
  if ((lower.array() > upper.array()).any() || lower.hasNaN() || upper.hasNaN()) {
    throw InvalidInput(where + ": every lower bound must be at most its upper bound");
  }
  detail::require_finite(h, where, "H");
  detail::require_finite(g, where, "g");
  if (k == 0) return Eigen::VectorXd();  // nothing to solve for
  const Eigen::Array<bool, Eigen::Dynamic, 1> fixed = lower.array() == upper.array();
  Eigen::Array<bool, Eigen::Dynamic, 1> held = fixed;
  Eigen::VectorXd at = fixed.select(lower, Eigen::VectorXd::Zero(k));
  Eigen::VectorXd x(k);
  const double eps = 1e-12 * std::max(1.0, g.cwiseAbs().maxCoeff());
  for (Eigen::Index round = 0; round < 4 * k + 10; ++round) {
    std::vector<Eigen::Index> free, hold;
    for (Eigen::Index i = 0; i < k; ++i) (held[i] ? hold : free).push_back(i);
    x = held.select(at, Eigen::VectorXd::Zero(k));
    if (!free.empty()) {
      const auto f = static_cast<Eigen::Index>(free.size());
      Eigen::MatrixXd hff(f, f);
      Eigen::VectorXd rhs(f);
      for (Eigen::Index a = 0; a < f; ++a) {
        rhs[a] = g[free[static_cast<size_t>(a)]];
        for (Eigen::Index j : hold) rhs[a] -= h(free[static_cast<size_t>(a)], j) * at[j];
        for (Eigen::Index b = 0; b < f; ++b) {
          hff(a, b) = h(free[static_cast<size_t>(a)], free[static_cast<size_t>(b)]);
        }
      }
      const Eigen::VectorXd xf = hff.ldlt().solve(rhs);
      for (Eigen::Index a = 0; a < f; ++a) x[free[static_cast<size_t>(a)]] = xf[a];
    }
    bool out = false;
    for (Eigen::Index i : free) {
      if (x[i] < lower[i] || x[i] > upper[i]) {
        at[i] = std::clamp(x[i], lower[i], upper[i]);
        held[i] = out = true;
      }
    }
    if (out) continue;
    const Eigen::VectorXd grad = h * x - g;
    Eigen::Index back = -1;
    for (Eigen::Index i : hold) {
      if (fixed[i]) continue;
      const bool inward =
          (at[i] <= lower[i] && grad[i] < -eps) || (at[i] >= upper[i] && grad[i] > eps);
      if (inward && (back < 0 || std::abs(grad[i]) > std::abs(grad[back]))) back = i;
    }
    if (back < 0) break;
    held[back] = false;
  }
  return x.cwiseMax(lower).cwiseMin(upper);
}

}  // namespace mimic
