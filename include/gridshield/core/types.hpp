// SPDX-License-Identifier: MIT
// Scalar, index and vector aliases shared by every module.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace gridshield {

/// Index type of every dimension (Eigen's, so sizes pass to Eigen without casts).
using Index = Eigen::Index;

/// Marker for a dimension known only at run time (Eigen's `Dynamic`).
inline constexpr Index Dynamic = Eigen::Dynamic;

/// Plant-side arithmetic is double: power-flow mismatches of 1e-8 p.u. need it.
using Scalar = double;

using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;
using VecXf = Eigen::VectorXf;
using MatXf = Eigen::MatrixXf;

}  // namespace gridshield
