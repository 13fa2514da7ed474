#include "convert.h"

#include <sstream>

namespace dualasm::bindings {

std::string shape_of(const py::array& a) {
  std::ostringstream s;
  s << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
  s << (a.ndim() == 1 ? ",)" : ")");
  return s.str();
}

namespace {
Array as_array(const py::handle& h, const std::string& what) {
  if (h.is_none()) throw InputError(what + " must be an array of numbers, got None");
  Array a = Array::ensure(h);  // null (error cleared) when h is not numeric
  if (!a) throw InputError(what + " must be an array of numbers");
  return a;
}

std::string join(const std::vector<std::string>& names) {
  return names.empty() ? "" : names.front() + ".." + names.back();
}
}  // namespace

Eigen::VectorXd to_vector(const py::handle& h, Eigen::Index n, const std::string& what,
                          const std::string& hint) {
  Array a = as_array(h, what);
  if (a.ndim() != 1 || a.shape(0) != n) {
    std::ostringstream msg;
    msg << what << " has shape " << shape_of(a) << ", expected (" << n << ",)" << hint;
    throw InputError(msg.str());
  }
  Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXd>(a.data(), n);
  require_finite(v, what);
  return v;
}

Eigen::MatrixXd to_rows(const py::handle& h, const std::string& what, const std::string& hint) {
  Array a = as_array(h, what);
  if (a.ndim() != 2 || a.shape(0) < 1 || a.shape(1) < 1)
    throw InputError(what + " has shape " + shape_of(a) + ", expected (N, n) with N, n ≥ 1" + hint);
  Eigen::MatrixXd M =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          a.data(), a.shape(0), a.shape(1));
  if (!M.allFinite()) throw InputError(what + " has non-finite entries (NaN or inf)");
  return M;
}

Vector6 to_q6(const py::handle& q, const RobotModel& model, Arm arm, const std::string& what) {
  const std::string hint = ": the " + std::string(to_string(arm)) + " arm has 6 joints (" +
                           join(model.joint_names(arm)) + ")";
  return to_vector(q, kArmDof, what, hint);
}

Vector12 to_q12(const py::handle& q, const RobotModel& model, const std::string& what) {
  const std::string hint = ": [" + join(model.joint_names(Arm::Right)) + ", " +
                           join(model.joint_names(Arm::Left)) + "] in rad";
  return to_vector(q, kDualDof, what, hint);
}

Eigen::Isometry3d to_pose(const py::handle& T, const std::string& what) {
  Array a = as_array(T, what);
  if (a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4)
    throw InputError(what + " has shape " + shape_of(a) +
                     ", expected a (4, 4) homogeneous transform");
  Eigen::Matrix4d M = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.data());
  return to_isometry(M, what);
}

std::vector<Eigen::Isometry3d> to_poses(const py::handle& T, const std::string& what) {
  Array a = as_array(T, what);
  if (a.ndim() == 2) return {to_pose(a, what)};
  if (a.ndim() != 3 || a.shape(1) != 4 || a.shape(2) != 4)
    throw InputError(what + " has shape " + shape_of(a) + ", expected (N, 4, 4) transforms");
  std::vector<Eigen::Isometry3d> out(static_cast<std::size_t>(a.shape(0)));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) {
    Eigen::Matrix4d M =
        Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.data() + 16 * i);
    out[i] = to_isometry(M, what + "[" + std::to_string(i) + "]");
  }
  return out;
}

Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> to_matrix(
    const py::handle& h, Eigen::Index cols, const std::string& what) {
  Array a = as_array(h, what);
  if (a.ndim() != 2 || a.shape(1) != cols)
    throw InputError(what + " has shape " + shape_of(a) + ", expected (N, " + std::to_string(cols) +
                     ")");
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> M =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          a.data(), a.shape(0), cols);
  if (!M.allFinite()) throw InputError(what + " has non-finite entries (NaN or inf)");
  return M;
}

py::array_t<double> from_pose(const Eigen::Isometry3d& T) {
  py::array_t<double> out({4, 4});
  Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(out.mutable_data()) = T.matrix();
  return out;
}

py::array_t<double> from_poses(const std::vector<Eigen::Isometry3d>& T) {
  py::array_t<double> out({static_cast<py::ssize_t>(T.size()), py::ssize_t(4), py::ssize_t(4)});
  for (std::size_t i = 0; i < T.size(); ++i)
    Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(out.mutable_data() + 16 * i) =
        T[i].matrix();
  return out;
}

}  // namespace dualasm::bindings
