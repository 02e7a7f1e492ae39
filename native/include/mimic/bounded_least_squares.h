#pragma once
/// @file bounded_least_squares.h
/// A small dense quadratic problem with a box around each unknown, solved by an active set.

#include <Eigen/Core>

namespace mimic {

/// argmin ½ xᵀHx − gᵀx subject to lower ≤ x ≤ upper (H symmetric positive definite; bounds may
/// be infinite, and lower = upper holds a variable), by an active set: variables that leave their
/// box are held at the bound, and a held one is let go when its gradient points back inside.
/// @throws InvalidInput for mismatched sizes or crossed bounds
Eigen::VectorXd bounded_least_squares(const Eigen::MatrixXd& h, const Eigen::VectorXd& g,
                                      const Eigen::VectorXd& lower, const Eigen::VectorXd& upper);

}  // namespace mimic
