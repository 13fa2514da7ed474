// Shared helpers of the planning bindings (see bind_planning.h).
#include "bind_planning.h"

namespace dualasm::bindings {

Vector12 to_v12(const py::handle& h, const std::string& what) {
  if (h.is_none()) throw InputError(what + " must be an array of 12 numbers, got None");
  Array a = Array::ensure(h);
  if (!a) throw InputError(what + " must be an array of numbers");
  if (a.ndim() != 1 || a.shape(0) != kDualDof)
    throw InputError(what + " has shape " + shape_of(a) +
                     ", expected (12,): [RARM_JOINT0..5, LARM_JOINT0..5] in rad");
  Vector12 v = Eigen::Map<const Vector12>(a.data());
  require_finite(v, what);
  return v;
}

JointPath to_path(const py::handle& h, const std::string& what) {
  const auto M = to_matrix(h, kDualDof, what);
  JointPath out(static_cast<std::size_t>(M.rows()));
  for (Eigen::Index i = 0; i < M.rows(); ++i) out[i] = M.row(i).transpose();
  return out;
}

py::array_t<double> from_path(const JointPath& path) {
  py::array_t<double> out({static_cast<py::ssize_t>(path.size()), py::ssize_t(kDualDof)});
  for (std::size_t i = 0; i < path.size(); ++i)
    Eigen::Map<Vector12>(out.mutable_data() + kDualDof * i) = path[i];
  return out;
}

py::list pairs_list(const std::vector<CollisionPair>& pairs) {
  py::list out;
  for (const auto& p : pairs) out.append(py::make_tuple(p.first, p.second));
  return out;
}

}  // namespace dualasm::bindings
