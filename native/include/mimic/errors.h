#pragma once
/// @file errors.h
/// The two kinds of failure the core reports. pybind11 maps them to Python by itself:
/// InvalidInput (a std::invalid_argument) becomes ValueError, SolverError (a std::runtime_error)
/// becomes RuntimeError. Messages start with the name of the function that raised them.

#include <stdexcept>
#include <string>

namespace mimic {

/// The caller passed something the function cannot work with: wrong shape, NaN, too few points.
class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Valid input, but the numerical method failed (for example a singular system).
class SolverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace mimic
