#pragma once
// The Python IkSolver, shared by the bindings that plan with IK (assembly search, straight
// lines) so that they reuse its seed table instead of building their own.
#include <pybind11/typing.h>

#include <array>
#include <cstdint>
#include <memory>

#include "dualasm/kinematics/ik_solver.h"

namespace dualasm::bindings {

/// A solver that keeps its model alive: the deleter holds the model, so whoever shares the
/// solver (a search's worker threads, a straight-line planner) needs no separate model handle.
std::shared_ptr<const IkSolver> make_shared_ik(std::shared_ptr<RobotModel> model, Arm arm,
                                               int table_size, std::uint64_t table_seed = 1);

/// _core.IkSolver: the shared, immutable solver plus the scratch of single (GIL-holding)
/// solves; other users take `solver` and make their own workspaces.
struct PyIkSolver {
  PyIkSolver(std::shared_ptr<RobotModel> m, Arm arm, int table_size, std::uint64_t table_seed);
  std::shared_ptr<RobotModel> model;
  std::shared_ptr<const IkSolver> solver;
  std::unique_ptr<IkWorkspace> ws;
};

/// An `IkSolver | None` argument (typed so in the stubs).
using OptionalIk = pybind11::typing::Optional<PyIkSolver>;

/// The solvers of both arms for a planner on `model`: the given ones when not None (checked to
/// be for that model and arm), otherwise new ones with seed tables of `table_size` entries.
std::array<std::shared_ptr<const IkSolver>, 2> ik_pair(const std::shared_ptr<RobotModel>& model,
                                                       const OptionalIk& right,
                                                       const OptionalIk& left, int table_size);

}  // namespace dualasm::bindings
