// Bindings of the handover-pose search: _core.HandoverSearch owns its collision scenes and
// shares (or builds) its IK solvers, so repeated searches on one part pay for them once.
#include <pybind11/stl.h>

#include <memory>
#include <optional>

#include "bind_ik_solver.h"
#include "bind_mesh.h"
#include "convert.h"
#include "dualasm/assembly/handover_search.h"
#include "signal_termination.h"

namespace dualasm::bindings {

namespace {

struct PyHandoverSearch {
  std::shared_ptr<RobotModel> model;
  std::shared_ptr<HandModel> hand;
  std::array<std::shared_ptr<const IkSolver>, 2> ik;
  std::unique_ptr<HandoverCollision> collision;
  std::unique_ptr<HandoverSearch> search;
};

std::vector<PartGrasp> grasps_of(const py::handle& h, const std::string& what) {
  const auto t = h.cast<py::tuple>();
  if (t.size() != 3) throw InputError(what + " must be (poses, widths, scores)");
  const auto n = [](const py::handle& a) { return py::array_t<double>::ensure(a).size(); };
  if (n(t[0]) == 0 && n(t[1]) == 0 && n(t[2]) == 0) return {};  // no grasps: infeasible
  const auto T = to_poses(t[0], what + ": poses (T_part_tcp)");
  const auto W =
      to_matrix(py::array_t<double>::ensure(t[1]).reshape({-1, 1}), 1, what + ": widths");
  const auto S =
      to_matrix(py::array_t<double>::ensure(t[2]).reshape({-1, 1}), 1, what + ": scores");
  if (static_cast<std::size_t>(W.rows()) != T.size() ||
      static_cast<std::size_t>(S.rows()) != T.size())
    throw InputError(what + ": " + std::to_string(T.size()) + " poses, " +
                     std::to_string(W.rows()) + " widths and " + std::to_string(S.rows()) +
                     " scores; expected one width and one score per pose");
  std::vector<PartGrasp> out(T.size());
  for (std::size_t i = 0; i < T.size(); ++i) out[i] = {T[i], W(i, 0), S(i, 0)};
  return out;
}

/// (N, 4, 4) poses, N = 0 allowed (to_poses wants N ≥ 1).
std::vector<Eigen::Isometry3d> poses_or_none(const py::handle& h, const std::string& what) {
  const auto a = py::array_t<double>::ensure(h);
  if (a && a.size() == 0) return {};
  return to_poses(h, what);
}

py::array_t<double> q12(const Vector12& q) {
  py::array_t<double> out(12);
  for (int i = 0; i < 12; ++i) out.mutable_at(i) = q[i];
  return out;
}

}  // namespace

void bind_handover_search(py::module_& m) {
  py::class_<HandoverSolution>(m, "HandoverSolution",
                               "One feasible handover (see dualasm.handover.HandoverSolution).")
      .def_readonly("candidate", &HandoverSolution::candidate, "Index into the candidates.")
      .def_property_readonly(
          "T_world_part", [](const HandoverSolution& s) { return from_pose(s.T_world_part); },
          "(4, 4) pose of the part at the handover.")
      .def_readonly("giving_grasp", &HandoverSolution::giving_grasp,
                    "Index into the giving grasps.")
      .def_readonly("receiving_grasp", &HandoverSolution::receiving_grasp,
                    "Index into the receiving grasps.")
      .def_property_readonly(
          "q_handover", [](const HandoverSolution& s) { return q12(s.q_handover); },
          "(12,) rad, both hands on the part.")
      .def_property_readonly(
          "q_pregrasp", [](const HandoverSolution& s) { return q12(s.q_pregrasp); },
          "(12,) rad, the receiving arm at its pre-grasp, the giving arm holding.")
      .def_readonly("score", &HandoverSolution::score, "Weighted score, higher is better.")
      .def_readonly("score_terms", &HandoverSolution::score_terms,
                    "(grasp, joint_margin, manipulability, separation), each in [0, 1].");

  py::class_<HandoverResult>(m, "HandoverResult", "Raw result of HandoverSearch.search.")
      .def_readonly("status", &HandoverResult::status,
                    "Status.success, .infeasible, .timeout or .cancelled.")
      .def_readonly("solutions", &HandoverResult::solutions, "Best score first.")
      .def_readonly("funnel", &HandoverResult::funnel, "Stages in the order applied.")
      .def_readonly("candidates_examined", &HandoverResult::candidates_examined)
      .def_readonly("wall_time", &HandoverResult::wall_time, "s")
      .def_readonly("time_ik", &HandoverResult::time_ik, "s in IK and the approach line")
      .def_readonly("time_hand", &HandoverResult::time_hand, "s in hand-only checks")
      .def_readonly("time_state", &HandoverResult::time_state, "s in full-state checks")
      .def_readonly("ik_calls", &HandoverResult::ik_calls, "IK solves run");

  py::class_<PyHandoverSearch>(
      m, "HandoverSearch",
      "The handover-pose search (C++ dualasm::HandoverSearch) with its own collision scenes\n"
      "for one part. Build once per part; search() as often as needed.")
      .def(py::init([](std::shared_ptr<RobotModel> model, std::shared_ptr<HandModel> hand,
                       const py::handle& mesh, const py::handle& table,
                       const std::vector<std::pair<std::string, std::string>>& allowed,
                       int ik_table_size, const OptionalIk& ik_right, const OptionalIk& ik_left) {
             auto s = std::make_unique<PyHandoverSearch>();
             if (!model) throw InputError("model is None");
             if (!hand) throw InputError("hand is None");
             s->model = std::move(model);
             s->hand = std::move(hand);
             std::optional<TableBox> box;
             if (!table.is_none()) {
               const auto t = table.cast<py::tuple>();
               if (t.size() != 4)
                 throw InputError("table must be (top_height, (sx, sy), (cx, cy), thickness)");
               TableBox b;
               b.top_height = t[0].cast<double>();
               const auto sz = t[1].cast<std::array<double, 2>>();
               const auto c = t[2].cast<std::array<double, 2>>();
               b.size = {sz[0], sz[1]};
               b.center = {c[0], c[1]};
               b.thickness = t[3].cast<double>();
               box = b;
             }
             const TriangleMesh part = to_triangle_mesh(mesh, "mesh");
             s->ik = ik_pair(s->model, ik_right, ik_left, ik_table_size);
             {
               py::gil_scoped_release release;
               s->collision =
                   std::make_unique<HandoverCollision>(s->model, s->hand, part, box, allowed);
             }
             s->search =
                 std::make_unique<HandoverSearch>(*s->model, *s->ik[0], *s->ik[1], *s->collision);
             return s.release();
           }),
           py::arg("model"), py::arg("hand"), py::kw_only(), py::arg("mesh"), py::arg("table"),
           py::arg("allowed") = std::vector<std::pair<std::string, std::string>>{},
           py::arg("ik_table_size") = 20000, py::arg("ik_right") = py::none(),
           py::arg("ik_left") = py::none(),
           "mesh: TriangleMesh or (V (n,3) m, F (m,3)) in the part frame; table: None or\n"
           "(top_height, (sx, sy), (cx, cy), thickness) m; allowed: [(body, body)] pairs never\n"
           "reported in full-state checks; ik_right / ik_left: IkSolvers of this model to share.")
      .def(
          "search",
          [](const PyHandoverSearch& s, const py::handle& giving_grasps,
             const py::handle& receiving_grasps, const std::vector<int>& giving_ids,
             const std::vector<int>& receiving_ids, const std::string& giving_arm,
             const py::handle& candidates, double approach_distance, double open_width,
             double symmetry_margin, const py::handle& q_home, std::uint64_t seed,
             int max_solutions, const std::optional<Termination>& termination, double time_budget,
             int ik_max_attempts, bool symmetry_filter, bool workspace_test, bool approach_line,
             bool reasons, double release_opening, double retreat_distance,
             const std::array<double, 4>& weights) {
            HandoverProblem p;
            p.giving_grasps = grasps_of(giving_grasps, "giving_grasps");
            p.receiving_grasps = grasps_of(receiving_grasps, "receiving_grasps");
            p.giving_ids = giving_ids;
            p.receiving_ids = receiving_ids;
            p.giving_arm = arm_from_string(giving_arm);
            p.candidates = poses_or_none(candidates, "candidates (T_world_part)");
            p.approach_distance = approach_distance;
            p.open_width = open_width;
            p.symmetry_margin = symmetry_margin;
            p.q_home = to_q12(q_home, *s.model, "q_home");
            HandoverOptions o;
            o.seed = seed;
            o.max_solutions = max_solutions;
            o.ik.max_attempts = ik_max_attempts;
            o.symmetry_filter = symmetry_filter;
            o.workspace_test = workspace_test;
            o.approach_line = approach_line;
            o.reasons = reasons;
            o.release_opening = release_opening;
            o.retreat_distance = retreat_distance;
            o.weights = {weights[0], weights[1], weights[2], weights[3]};
            if (!(time_budget >= 0) || std::isnan(time_budget))
              throw InputError("time_budget must be ≥ 0 s (0 = none), got " +
                               std::to_string(time_budget));
            SignalTermination guard(termination, time_budget);
            HandoverResult r;
            {
              py::gil_scoped_release release;
              r = s.search->search(p, o, guard.get());
            }
            guard.rethrow();
            return r;
          },
          py::kw_only(), py::arg("giving_grasps"), py::arg("receiving_grasps"),
          py::arg("giving_ids"), py::arg("receiving_ids"), py::arg("giving_arm"),
          py::arg("candidates"), py::arg("approach_distance"), py::arg("open_width"),
          py::arg("symmetry_margin"), py::arg("q_home"), py::arg("seed") = 0,
          py::arg("max_solutions") = 0, py::arg("termination") = py::none(),
          py::arg("time_budget") = 0.0, py::arg("ik_max_attempts") = 7,
          py::arg("symmetry_filter") = true, py::arg("workspace_test") = true,
          py::arg("approach_line") = true, py::arg("reasons") = true,
          py::arg("release_opening") = 0.0, py::arg("retreat_distance") = 0.05,
          py::arg("weights") = std::array<double, 4>{1.0, 1.0, 1.0, 0.5},
          "Run one search without the GIL. *_grasps: (poses (N,4,4) T_part_tcp, widths (N,) m,\n"
          "scores (N,)); *_ids: grasp indices to try, in order; giving_arm 'right' | 'left';\n"
          "candidates (K,4,4) T_world_part; approach_distance, open_width, symmetry_margin m;\n"
          "q_home (12,) rad; max_solutions 0 = all; termination: a Termination or None,\n"
          "time_budget s (0 = none): Status.timeout / .cancelled with the solutions so far;\n"
          "Ctrl-C raises KeyboardInterrupt. Deterministic for a seed.")
      .def(
          "hands_collide",
          [](const PyHandoverSearch& s, const py::handle& Tr, double wr, const py::handle& Tl,
             double wl) {
            return s.collision->hands_hit(to_pose(Tr, "T_right"), wr, to_pose(Tl, "T_left"), wl)
                .hit();
          },
          py::arg("T_right"), py::arg("width_right"), py::arg("T_left"), py::arg("width_left"),
          "The search's own hand-vs-hand query (poses (4,4) in one frame, widths m).");
}

}  // namespace dualasm::bindings
