// Bindings of the assembly-pose search: the candidate filters and _core.AssemblySearch, which
// owns its collision scenes and shares (or builds) its IK solvers, so that repeated searches
// pay for them once.
#include <pybind11/stl.h>

#include <memory>
#include <mutex>
#include <optional>

#include "bind_ik_solver.h"
#include "bind_mesh.h"
#include "convert.h"
#include "dualasm/assembly/assembly_search.h"
#include "dualasm/assembly/scene_assembly_collision.h"
#include "signal_termination.h"

namespace dualasm::bindings {

namespace {

/// Everything a search needs, owned together (the search keeps references into it).
struct PyAssemblySearch {
  std::shared_ptr<RobotModel> model;
  std::shared_ptr<HandModel> hand;
  std::array<std::shared_ptr<const IkSolver>, 2> ik;  ///< right, left; maybe shared
  std::unique_ptr<SceneAssemblyCollision> collision;
  std::unique_ptr<AssemblySearch> search;
  /// Scratch of the single IK queries (ik()), which may run without the GIL.
  mutable std::mutex ik_mutex;
  mutable std::array<std::unique_ptr<IkWorkspace>, 2> ik_ws;
};

std::vector<PartGrasp> to_grasps(const py::handle& poses, const py::handle& widths,
                                 const py::handle& scores, const std::string& part) {
  const auto T = to_poses(poses, "grasps of part " + part + ": poses (T_part_tcp)");
  const auto W = to_matrix(py::array_t<double>::ensure(widths).reshape({-1, 1}), 1,
                           "grasps of part " + part + ": widths");
  const auto S = to_matrix(py::array_t<double>::ensure(scores).reshape({-1, 1}), 1,
                           "grasps of part " + part + ": scores");
  if (static_cast<std::size_t>(W.rows()) != T.size() ||
      static_cast<std::size_t>(S.rows()) != T.size())
    throw InputError("grasps of part " + part + ": " + std::to_string(T.size()) + " poses, " +
                     std::to_string(W.rows()) + " widths and " + std::to_string(S.rows()) +
                     " scores; expected one width and one score per pose");
  std::vector<PartGrasp> out(T.size());
  for (std::size_t i = 0; i < T.size(); ++i) out[i] = {T[i], W(i, 0), S(i, 0)};
  return out;
}

Eigen::Vector3d to_vec3(const py::handle& v, const std::string& what) {
  const auto M = to_matrix(py::array_t<double>::ensure(v).reshape({1, -1}), 3, what);
  return M.row(0).transpose();
}

py::array_t<double> q12_of(const std::array<Vector6, 2>& q) {
  py::array_t<double> out(12);
  for (int a = 0; a < 2; ++a)
    for (int j = 0; j < 6; ++j) out.mutable_at(6 * a + j) = q[a][j];
  return out;
}

}  // namespace

void bind_assembly_search(py::module_& m) {
  m.def(
      "side_ok",
      [](const std::string& arm, const py::handle& p, double margin) {
        return side_ok(arm_from_string(arm), to_vec3(p, "p_world"), margin);
      },
      py::arg("arm"), py::arg("p_world"), py::arg("margin"),
      "Side constraint: the point p_world (3,) m of the part held by arm lies on that arm's\n"
      "side of the centre plane y = 0 with margin m of slack (right: y <= margin, left:\n"
      "y >= -margin).");
  m.def(
      "symmetry_ok",
      [](const py::handle& pr, const py::handle& pl, double margin) {
        return symmetry_ok(to_vec3(pr, "p_right_tcp"), to_vec3(pl, "p_left_tcp"), margin);
      },
      py::arg("p_right_tcp"), py::arg("p_left_tcp"), py::arg("margin"),
      "Symmetry prefilter: y(right TCP) <= y(left TCP) + margin (world frame, m).");

  m.def("assembly_ik_seed", &assembly_ik_seed, py::arg("seed"), py::arg("arm"), py::arg("part"),
        py::arg("grasp"), py::arg("candidate"), py::arg("pose"),
        "The IK seed the search gives one target (arm 0 right / 1 left, part 0 A / 1 B,\n"
        "candidate -1 for table poses, pose 0 pre-grasp, 1 grasp, 2 assembly, 3 pre-assembly).");

  py::class_<AssemblySolution>(m, "AssemblySolution",
                               "One feasible assembly (see dualasm.assembly.Solution).")
      .def_readonly("candidate", &AssemblySolution::candidate, "Index into the candidate poses.")
      .def_property_readonly(
          "arm_for_A", [](const AssemblySolution& s) { return to_string(s.arm_for_A); },
          "The arm holding part A.")
      .def_property_readonly(
          "T_world_A", [](const AssemblySolution& s) { return from_pose(s.T_world_A); },
          "(4, 4) pose of A at assembly.")
      .def_property_readonly(
          "T_world_B", [](const AssemblySolution& s) { return from_pose(s.T_world_B); },
          "(4, 4) pose of B at assembly.")
      .def_readonly("part", &AssemblySolution::part,
                    "(right, left): the part each arm holds, 0 = A, 1 = B.")
      .def_readonly("grasp", &AssemblySolution::grasp,
                    "(right, left): the grasp id each arm uses (index into its part's grasps).")
      .def_property_readonly(
          "q_pregrasp", [](const AssemblySolution& s) { return q12_of(s.q_pregrasp); },
          "(12,) rad at pre-grasp.")
      .def_property_readonly(
          "q_grasp", [](const AssemblySolution& s) { return q12_of(s.q_grasp); },
          "(12,) rad at grasp.")
      .def_property_readonly(
          "q_preassembly", [](const AssemblySolution& s) { return q12_of(s.q_preassembly); },
          "(12,) rad at pre-assembly.")
      .def_property_readonly(
          "q_assembly", [](const AssemblySolution& s) { return q12_of(s.q_assembly); },
          "(12,) rad at assembly.")
      .def_readonly("score", &AssemblySolution::score, "Weighted score, higher is better.")
      .def_readonly("score_terms", &AssemblySolution::score_terms,
                    "(grasp, joint_margin, manipulability, separation), each in [0, 1].");

  py::class_<FunnelStage>(m, "FunnelStage", "Candidates one filter stage examined and passed.")
      .def_readonly("name", &FunnelStage::name)
      .def_readonly("arm", &FunnelStage::arm, "\"right\", \"left\" or \"both\".")
      .def_readonly("tested", &FunnelStage::tested)
      .def_readonly("passed", &FunnelStage::passed)
      .def_readonly("reasons", &FunnelStage::reasons,
                    "[(reason, count)] of the rejections, most frequent first (ties by name).");

  py::class_<SearchResult>(m, "SearchResult", "Raw result of AssemblySearch.search.")
      .def_readonly("status", &SearchResult::status,
                    "Status.success, .infeasible, .timeout or .cancelled.")
      .def_property_readonly("method", [](const SearchResult& r) { return to_string(r.method); })
      .def_readonly("solutions", &SearchResult::solutions, "Best score first.")
      .def_readonly("funnel", &SearchResult::funnel, "Stages in the order applied.")
      .def_property_readonly(
          "pairs_per_candidate",
          [](const SearchResult& r) {
            py::list out;
            for (const auto& c : r.pairs_per_candidate)
              out.append(py::make_tuple(c.candidate, to_string(c.arm_for_A), c.pairs));
            return out;
          },
          "[(candidate, arm_for_A, feasible pairs)] per candidate examined.")
      .def_readonly("candidates_examined", &SearchResult::candidates_examined)
      .def_readonly("wall_time", &SearchResult::wall_time, "s")
      .def_readonly("time_hand", &SearchResult::time_hand, "s, thread time in hand-only checks")
      .def_readonly("time_ik", &SearchResult::time_ik, "s, thread time in IK")
      .def_readonly("time_state", &SearchResult::time_state, "s, thread time in full-state checks")
      .def_readonly("ik_calls", &SearchResult::ik_calls, "IK solves run (cache misses)");

  py::class_<PyAssemblySearch>(
      m, "AssemblySearch",
      "The assembly-pose search (C++ dualasm::AssemblySearch) with its own collision scenes\n"
      "and the given IK solvers (or its own). Build once per task; search() as often as needed.")
      .def(py::init([](std::shared_ptr<RobotModel> model, std::shared_ptr<HandModel> hand,
                       const py::handle& mesh_A, const py::handle& mesh_B,
                       const py::handle& grasps_A, const py::handle& grasps_B,
                       const py::handle& T_A_B, const py::handle& direction_A, double retreat,
                       const py::handle& T_world_A_table, const py::handle& T_world_B_table,
                       const py::handle& center_A, const py::handle& center_B,
                       const py::handle& candidates, const std::vector<std::string>& arm_for_A,
                       double approach_distance, double open_width, double side_margin,
                       double symmetry_margin, const py::handle& q_home, const py::handle& table,
                       const std::vector<std::pair<std::string, std::string>>& allowed,
                       int ik_table_size, const OptionalIk& ik_right, const OptionalIk& ik_left) {
             auto s = std::make_unique<PyAssemblySearch>();
             s->model = std::move(model);
             s->hand = std::move(hand);
             if (!s->model) throw InputError("model is None");
             if (!s->hand) throw InputError("hand is None");
             AssemblyProblem p;
             const auto g = [](const py::handle& h, const char* part) {
               const auto t = h.cast<py::tuple>();
               if (t.size() != 3)
                 throw InputError(std::string("grasps of part ") + part +
                                  " must be (poses, widths, scores)");
               return to_grasps(t[0], t[1], t[2], part);
             };
             p.grasps = {g(grasps_A, "A"), g(grasps_B, "B")};
             p.T_A_B = to_pose(T_A_B, "T_A_B");
             p.direction_A = to_vec3(direction_A, "direction_A");
             p.retreat = retreat;
             p.T_world_table = {to_pose(T_world_A_table, "T_world_A_table"),
                                to_pose(T_world_B_table, "T_world_B_table")};
             p.center = {to_vec3(center_A, "center_A"), to_vec3(center_B, "center_B")};
             p.candidates = to_poses(candidates, "candidates (T_world_A)");
             p.arm_for_A.clear();
             for (const auto& a : arm_for_A) p.arm_for_A.push_back(arm_from_string(a));
             p.approach_distance = approach_distance;
             p.open_width = open_width;
             p.side_margin = side_margin;
             p.symmetry_margin = symmetry_margin;
             p.q_home = to_q12(q_home, *s->model, "q_home");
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
             p.validate();
             const std::array<TriangleMesh, 2> meshes = {to_triangle_mesh(mesh_A, "mesh_A"),
                                                         to_triangle_mesh(mesh_B, "mesh_B")};
             s->ik = ik_pair(s->model, ik_right, ik_left, ik_table_size);
             {
               py::gil_scoped_release release;
               s->collision = std::make_unique<SceneAssemblyCollision>(
                   s->model, s->hand, meshes, p.T_world_table, box, allowed);
             }
             s->search = std::make_unique<AssemblySearch>(*s->model, *s->ik[0], *s->ik[1],
                                                          *s->collision, std::move(p));
             return s.release();
           }),
           py::arg("model"), py::arg("hand"), py::kw_only(), py::arg("mesh_A"), py::arg("mesh_B"),
           py::arg("grasps_A"), py::arg("grasps_B"), py::arg("T_A_B"), py::arg("direction_A"),
           py::arg("retreat"), py::arg("T_world_A_table"), py::arg("T_world_B_table"),
           py::arg("center_A"), py::arg("center_B"), py::arg("candidates"), py::arg("arm_for_A"),
           py::arg("approach_distance"), py::arg("open_width"), py::arg("side_margin"),
           py::arg("symmetry_margin"), py::arg("q_home"), py::arg("table"),
           py::arg("allowed") = std::vector<std::pair<std::string, std::string>>{},
           py::arg("ik_table_size") = 20000, py::arg("ik_right") = py::none(),
           py::arg("ik_left") = py::none(),
           "meshes: TriangleMesh or (V (n,3) m, F (m,3)); grasps_*: (poses (N,4,4) T_part_tcp,\n"
           "widths (N,) m, scores (N,)); T_A_B, T_world_*_table (4,4); direction_A (3,) unit,\n"
           "A's frame; retreat, approach_distance, open_width, margins in m; centers (3,) in\n"
           "the part frames; candidates (K,4,4) T_world_A; arm_for_A: ['right'] / ['left'] /\n"
           "['right', 'left']; q_home (12,) rad; table: None or (top_height, (sx, sy),\n"
           "(cx, cy), thickness) m; allowed: [(body, body)] pairs never reported in full-state\n"
           "checks; ik_right / ik_left: IkSolvers of this model to share (their seed tables are\n"
           "not rebuilt), else new ones with seed tables of ik_table_size entries.")
      .def(
          "search",
          [](const PyAssemblySearch& s, const std::string& method, std::uint64_t seed, int workers,
             int max_solutions, const std::optional<Termination>& termination,
             const std::vector<int>& candidate_order, int ik_max_attempts, bool side_constraint,
             bool symmetry_filter, bool workspace_test, const std::array<double, 4>& weights,
             bool reasons, bool straight_lines, double lift_height, double retreat_distance,
             const std::string& retreat_arms, double release_opening) {
            SearchOptions o;
            o.method = search_method_from_string(method);
            o.seed = seed;
            o.workers = workers;
            o.max_solutions = max_solutions;
            o.candidate_order = candidate_order;
            o.ik.max_attempts = ik_max_attempts;
            o.side_constraint = side_constraint;
            o.symmetry_filter = symmetry_filter;
            o.workspace_test = workspace_test;
            o.reasons = reasons;
            o.lines.enabled = straight_lines;
            o.lines.lift_height = lift_height;
            o.lines.retreat_distance = retreat_distance;
            if (retreat_arms != "both" && retreat_arms != "insert")
              throw InputError("retreat_arms must be \"both\" or \"insert\", got \"" +
                               retreat_arms + "\"");
            o.lines.retreat_inserting_only = retreat_arms == "insert";
            if (!(lift_height >= 0) || !std::isfinite(lift_height))
              throw InputError("lift_height must be ≥ 0 m, got " + std::to_string(lift_height));
            if (!(retreat_distance >= 0) || !std::isfinite(retreat_distance))
              throw InputError("retreat_distance must be ≥ 0 m, got " +
                               std::to_string(retreat_distance));
            if (!(release_opening >= 0) || !(release_opening <= 0.5))
              throw InputError("release_opening must be in 0..0.5 m, got " +
                               std::to_string(release_opening));
            o.release_opening = release_opening;
            o.weights = {weights[0], weights[1], weights[2], weights[3]};
            SignalTermination guard(termination);  // the caller's, joined with Ctrl-C
            SearchResult r;
            {
              py::gil_scoped_release release;
              r = s.search->search(o, guard.get());
            }
            guard.rethrow();
            return r;
          },
          py::arg("method"), py::kw_only(), py::arg("seed") = 0, py::arg("workers") = 1,
          py::arg("max_solutions") = 0, py::arg("termination") = py::none(),
          py::arg("candidate_order") = std::vector<int>{}, py::arg("ik_max_attempts") = 7,
          py::arg("side_constraint") = true, py::arg("symmetry_filter") = true,
          py::arg("workspace_test") = true,
          py::arg("weights") = std::array<double, 4>{1.0, 1.0, 1.0, 0.5}, py::arg("reasons") = true,
          py::arg("straight_lines") = true, py::arg("lift_height") = 0.05,
          py::arg("retreat_distance") = 0.0, py::arg("retreat_arms") = "both",
          py::arg("release_opening") = 0.0,
          "Run one search without the GIL (method 'method1' | 'method2' | 'exhaustive').\n"
          "Deterministic for a seed and the same for any number of workers. termination: a\n"
          "Termination (None = none) ending the search with Status.timeout / .cancelled and\n"
          "the solutions so far; max_solutions 0 = all (exhaustive); candidate_order:\n"
          "candidate indices to try, in order (empty = all); reasons: record why each stage\n"
          "rejects (FunnelStage.reasons); straight_lines: the last stage checks that each arm\n"
          "follows the approach, the lift (lift_height m up), the insertion and the retreat\n"
          "(retreat_distance m back, by both hands or retreat_arms 'insert': the one holding\n"
          "B; 0 = none) in one IK branch (1 mm samples, no joint\n"
          "jump over 0.1 rad). release_opening (m): the hands are checked at assembly with the\n"
          "hand holding B that much wider than its grasp (it must open to let go). Ctrl-C\n"
          "raises KeyboardInterrupt.")
      .def(
          "check_hand",
          [](const PyAssemblySearch& s, const std::string& arm, const py::handle& T, double width,
             bool table, const py::handle& T_world_A, const py::handle& T_world_B) {
            HandObstacles obs;
            obs.table = table;
            Eigen::Isometry3d TA, TB;
            if (!T_world_A.is_none()) {
              TA = to_pose(T_world_A, "T_world_A");
              obs.parts[0] = &TA;
            }
            if (!T_world_B.is_none()) {
              TB = to_pose(T_world_B, "T_world_B");
              obs.parts[1] = &TB;
            }
            return s.collision->hand_collides(arm_from_string(arm), to_pose(T, "T_world_tcp"),
                                              width, obs);
          },
          py::arg("arm"), py::arg("T_world_tcp"), py::arg("width"), py::kw_only(),
          py::arg("table") = false, py::arg("T_world_A") = py::none(),
          py::arg("T_world_B") = py::none(),
          "The search's own hand-only query: whether the hand at T_world_tcp (4,4), jaw width\n"
          "(m), touches the table and/or part A / B at the given (4,4) poses.")
      .def(
          "state_valid",
          [](const PyAssemblySearch& s, const py::handle& q12, const py::handle& held,
             bool held_on_table) {
            std::array<ArmHolding, 2> h;
            const auto t = held.cast<py::tuple>();
            if (t.size() != 2) throw InputError("held must be (right, left)");
            for (int a = 0; a < 2; ++a) {
              const auto e = t[a].cast<py::tuple>();
              if (e.size() != 3)
                throw InputError("held[arm] must be (part or -1, T_tcp_part, width)");
              h[a].part = e[0].cast<int>();
              if (h[a].part >= 0) h[a].T_tcp_part = to_pose(e[1], "T_tcp_part");
              h[a].width = e[2].cast<double>();
            }
            return s.collision->state_valid(to_q12(q12, *s.model), h, held_on_table);
          },
          py::arg("q12"), py::arg("held"), py::kw_only(), py::arg("held_on_table") = false,
          "The search's own full-state query: q12 (12,) rad; held = ((part, T_tcp_part, width)\n"
          "right, (...) left) with part 0 = A, 1 = B, -1 = empty hand.")
      .def(
          "ik",
          [](const PyAssemblySearch& s, const std::string& arm, const py::handle& T,
             const py::handle& q_seed, std::uint64_t seed, int max_attempts) -> py::object {
            const Arm a = arm_from_string(arm);
            const IkSolver& ik = *s.ik[arm_index(a)];
            SearchOptions d;
            IkOptions o = d.ik;
            o.seed = seed;
            o.max_attempts = max_attempts;
            const Vector6 q0 = to_q6(q_seed, *s.model, a, "q_seed");
            const Eigen::Isometry3d target = to_pose(T, "T_world_tcp");
            IkResult r;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(s.ik_mutex);
              auto& w = s.ik_ws[arm_index(a)];
              if (!w) w = ik.make_workspace();
              r = ik.solve(target, &q0, o, *w);
            }
            if (!r.ok) return py::none();
            return py::cast(Eigen::VectorXd(r.q));
          },
          py::arg("arm"), py::arg("T_world_tcp"), py::arg("q_seed"), py::kw_only(), py::arg("seed"),
          py::arg("max_attempts") = 7,
          "The search's own single IK query (same solver and budget): (6,) rad or None.")
      .def(
          "hands_collide",
          [](const PyAssemblySearch& s, const py::handle& Tr, double wr, const py::handle& Tl,
             double wl) {
            return s.collision->hands_collide(to_pose(Tr, "T_world_right"), wr,
                                              to_pose(Tl, "T_world_left"), wl);
          },
          py::arg("T_world_right"), py::arg("width_right"), py::arg("T_world_left"),
          py::arg("width_left"), "The search's own hand-vs-hand query (poses (4,4), widths m).")
      .def(
          "parts_collide",
          [](const PyAssemblySearch& s,
             const py::handle&
                 T_A_B) { return s.collision->parts_collide(to_pose(T_A_B, "T_A_B")); },
          py::arg("T_A_B"),
          "The search's own part-vs-part query: whether A and B touch with B at T_A_B (4,4)\n"
          "in A's frame (asked once per search for assembly and pre-assembly).")
      .def_property_readonly(
          "num_candidates",
          [](const PyAssemblySearch&
                 s) { return static_cast<int>(s.search->problem().candidates.size()); },
          "Number of candidate poses.");
}

}  // namespace dualasm::bindings
