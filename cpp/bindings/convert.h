#pragma once
// Conversions at the Python boundary: every size and value is checked here, with a hint.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "dualasm/core/errors.h"
#include "dualasm/core/types.h"
#include "dualasm/kinematics/robot_model.h"

namespace dualasm::bindings {

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_of(const py::array& a);
/// A (6,) joint vector of `arm`; the message names the arm's joints on a size mismatch.
Vector6 to_q6(const py::handle& q, const RobotModel& model, Arm arm, const std::string& what = "q");
/// A (12,) joint vector [right 6, left 6].
Vector12 to_q12(const py::handle& q, const RobotModel& model, const std::string& what = "q12");
/// A (4,4) rigid transform.
Eigen::Isometry3d to_pose(const py::handle& T, const std::string& what);
/// An (N,4,4) stack of rigid transforms (a single (4,4) is accepted as N=1).
std::vector<Eigen::Isometry3d> to_poses(const py::handle& T, const std::string& what);
/// (N, cols) array of finite values.
Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> to_matrix(
    const py::handle& a, Eigen::Index cols, const std::string& what);

/// (n,) array of finite values; `hint` ends the size-mismatch message.
Eigen::VectorXd to_vector(const py::handle& a, Eigen::Index n, const std::string& what,
                          const std::string& hint = "");
/// (N, n) array of finite values with N, n ≥ 1 (any n); `hint` ends the shape message.
Eigen::MatrixXd to_rows(const py::handle& a, const std::string& what, const std::string& hint = "");

py::array_t<double> from_pose(const Eigen::Isometry3d& T);
py::array_t<double> from_poses(const std::vector<Eigen::Isometry3d>& T);

}  // namespace dualasm::bindings
