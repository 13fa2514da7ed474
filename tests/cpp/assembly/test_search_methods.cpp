// The three search strategies (Method 1, Method 2, Exhaustive) on the bundled peg-and-hole
// assembly (search_fixture_peg_hole.txt: the task as dualasm.assembly builds it, every 6th
// planned grasp, 96 candidates): every solution passes its checks when asked again one query at
// a time; Method 1's and Method 2's answers lie in Exhaustive's set and Method 2 answers at
// Exhaustive's first candidate; answers depend on the seed only, not on the worker count; a
// termination that fires gives Timeout / Cancelled with a subset of the full answer.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include "dualasm/assembly/assembly_search.h"
#include "dualasm/assembly/scene_assembly_collision.h"
#include "dualasm/collision/hand_model.h"
#include "dualasm/planning/straight_line.h"

using namespace dualasm;

namespace {

const std::string kData = DUALASM_SOURCE_DIR;
const std::string kUrdf = kData + "/urdf/nextage_open_2f85.urdf";
const std::string kFixture = kData + "/tests/cpp/assembly/search_fixture_peg_hole.txt";

Eigen::Isometry3d pose_of(const std::vector<double>& v, std::size_t at = 0) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = v.at(at + 4 * r + c);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M;
  return T;
}

/// The fixture's problem, table and allowed pairs.
struct Fixture {
  AssemblyProblem problem;
  TableBox table;
  std::vector<std::pair<std::string, std::string>> allowed;
};

Fixture read_fixture() {
  Fixture f;
  AssemblyProblem& p = f.problem;
  std::ifstream in(kFixture);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "allowed") {
      std::string a, b;
      s >> a >> b;
      f.allowed.emplace_back(a, b);
      continue;
    }
    std::vector<double> v;
    for (double x; s >> x;) v.push_back(x);
    if (key == "T_A_B") p.T_A_B = pose_of(v);
    if (key == "direction_A") p.direction_A = {v[0], v[1], v[2]};
    if (key == "retreat") p.retreat = v[0];
    if (key == "T_world_A_table") p.T_world_table[0] = pose_of(v);
    if (key == "T_world_B_table") p.T_world_table[1] = pose_of(v);
    if (key == "center_A") p.center[0] = {v[0], v[1], v[2]};
    if (key == "center_B") p.center[1] = {v[0], v[1], v[2]};
    if (key == "table") {
      f.table.top_height = v[0];
      f.table.size = {v[1], v[2]};
      f.table.center = {v[3], v[4]};
      f.table.thickness = v[5];
    }
    if (key == "approach_distance") p.approach_distance = v[0];
    if (key == "open_width") p.open_width = v[0];
    if (key == "side_margin") p.side_margin = v[0];
    if (key == "symmetry_margin") p.symmetry_margin = v[0];
    if (key == "q_home")
      for (int i = 0; i < 12; ++i) p.q_home[i] = v[i];
    if (key == "candidate") p.candidates.push_back(pose_of(v));
    if (key == "grasp_A" || key == "grasp_B")
      p.grasps[key == "grasp_A" ? 0 : 1].push_back({pose_of(v), v.at(16), v.at(17)});
  }
  return f;
}

/// The Robotiq 2F-85 as meshes/robotiq_2f85/hand.json describes it.
std::shared_ptr<const HandModel> robotiq_2f85() {
  const std::string dir = kData + "/meshes/robotiq_2f85/";
  std::vector<HandPiece> pieces = {
      {"coupling", load_mesh(dir + "coupling.stl"), 0, false},
      {"palm", load_mesh(dir + "palm.stl"), 0, false},
      {"finger_pos", load_mesh(dir + "finger.stl"), +1, false},
      {"finger_neg", load_mesh(dir + "finger.stl"), -1, true},
  };
  return std::make_shared<HandModel>("robotiq_2f85", std::move(pieces), 0.085);
}

/// Everything one search needs, built once for the whole test suite.
struct World {
  std::shared_ptr<const RobotModel> model;
  std::unique_ptr<IkSolver> ik_right, ik_left;
  std::unique_ptr<SceneAssemblyCollision> collision;
  std::unique_ptr<AssemblySearch> search;
};

const World& world() {
  static const World w = [] {
    World w;
    Fixture f = read_fixture();
    RobotModelOptions o;
    o.held_joints = {{"CHEST_JOINT0", 0.0}, {"HEAD_JOINT0", 0.0}, {"HEAD_JOINT1", 0.0}};
    w.model = std::make_shared<const RobotModel>(RobotModel::from_urdf_file(kUrdf, o));
    w.ik_right = std::make_unique<IkSolver>(*w.model, Arm::Right);
    w.ik_left = std::make_unique<IkSolver>(*w.model, Arm::Left);
    const std::string parts = kData + "/meshes/parts/peg_hole/";
    const std::array<TriangleMesh, 2> meshes = {load_mesh(parts + "block.stl"),
                                                load_mesh(parts + "peg.stl")};
    w.collision = std::make_unique<SceneAssemblyCollision>(
        w.model, robotiq_2f85(), meshes, f.problem.T_world_table, f.table, f.allowed);
    w.search = std::make_unique<AssemblySearch>(*w.model, *w.ik_right, *w.ik_left, *w.collision,
                                                std::move(f.problem));
    return w;
  }();
  return w;
}

bool have_data() { return std::filesystem::exists(kUrdf) && std::filesystem::exists(kFixture); }

SearchResult run(SearchMethod method, int workers = 1, std::uint64_t seed = 0,
                 const Termination& termination = Termination()) {
  SearchOptions o;
  o.method = method;
  o.workers = workers;
  o.seed = seed;
  return world().search->search(o, termination);
}

using Triple = std::tuple<int, int, int, int>;  // candidate, arm for A, right grasp, left grasp
std::set<Triple> triples(const SearchResult& r) {
  std::set<Triple> out;
  for (const auto& s : r.solutions)
    out.emplace(s.candidate, arm_index(s.arm_for_A), s.grasp[0], s.grasp[1]);
  return out;
}

const SearchMethod kMethods[] = {SearchMethod::Method1, SearchMethod::Method2,
                                 SearchMethod::Exhaustive};

void expect_near_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const char* what) {
  EXPECT_LT((a.translation() - b.translation()).norm(), 1e-5) << what;
  EXPECT_LT((a.linear() - b.linear()).norm(), 1e-4) << what;
}

}  // namespace

TEST(SearchMethods, EverySolutionPassesItsChecksAskedAgainOneByOne) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const World& w = world();
  const AssemblyProblem& p = w.search->problem();
  for (SearchMethod m : kMethods) {
    const SearchResult r = run(m, 2);
    ASSERT_EQ(r.status, Status::Success) << to_string(m);
    ASSERT_FALSE(r.solutions.empty()) << to_string(m);
    for (const AssemblySolution& s : r.solutions) {
      const CandidatePoses poses = candidate_poses(p, p.candidates[s.candidate]);
      expect_near_pose(s.T_world_A, poses.T_world_assembly[0], "T_world_A");
      expect_near_pose(s.T_world_B, poses.T_world_assembly[1], "T_world_B");
      std::array<ArmHolding, 2> held, empty;
      for (int a = 0; a < 2; ++a) {
        const Arm arm = Arm(a);
        const int part = s.part[a];
        EXPECT_EQ(part, (arm == s.arm_for_A) ? 0 : 1);
        const PartGrasp& g = p.grasps[part].at(s.grasp[a]);
        const Eigen::Isometry3d grasp = p.T_world_table[part] * g.T_part_tcp;
        expect_near_pose(w.model->fk(arm, s.q_grasp[a]), grasp, "grasp");
        expect_near_pose(w.model->fk(arm, s.q_pregrasp[a]),
                         pregrasp_pose(grasp, p.approach_distance), "pregrasp");
        expect_near_pose(w.model->fk(arm, s.q_assembly[a]),
                         poses.T_world_assembly[part] * g.T_part_tcp, "assembly");
        expect_near_pose(w.model->fk(arm, s.q_preassembly[a]),
                         poses.T_world_preassembly[part] * g.T_part_tcp, "preassembly");
        for (const auto* q : {&s.q_pregrasp, &s.q_grasp, &s.q_preassembly, &s.q_assembly})
          EXPECT_TRUE(w.model->within_limits(arm, (*q)[a], 1e-9));
        EXPECT_TRUE(side_ok(arm, poses.T_world_assembly[part] * p.center[part], p.side_margin));
        held[a] = {part, g.T_part_tcp.inverse(), g.width};
        empty[a].width = p.open_width;
      }
      EXPECT_TRUE(symmetry_ok(w.model->fk(Arm::Right, s.q_assembly[0]).translation(),
                              w.model->fk(Arm::Left, s.q_assembly[1]).translation(),
                              p.symmetry_margin + 1e-5));
      const auto q12 = [](const std::array<Vector6, 2>& q) {
        Vector12 v;
        v << q[0], q[1];
        return v;
      };
      EXPECT_TRUE(w.collision->state_valid(q12(s.q_assembly), held, false));
      EXPECT_TRUE(w.collision->state_valid(q12(s.q_preassembly), held, false));
      EXPECT_TRUE(w.collision->state_valid(q12(s.q_grasp), held, true));
      EXPECT_TRUE(w.collision->state_valid(q12(s.q_pregrasp), empty, false));
      const std::array<double, 4> t = w.search->score_terms(s);
      for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(t[i], s.score_terms[i]);
    }
  }
}

TEST(SearchMethods, Method1AndMethod2AnswersLieInTheExhaustiveSet) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const SearchResult all = run(SearchMethod::Exhaustive, 2);
  ASSERT_EQ(all.status, Status::Success);
  const std::set<Triple> full = triples(all);
  ASSERT_GT(full.size(), 1u);
  int first = std::numeric_limits<int>::max();
  for (const auto& s : all.solutions) first = std::min(first, s.candidate);
  for (SearchMethod m : {SearchMethod::Method1, SearchMethod::Method2}) {
    const SearchResult r = run(m);
    ASSERT_EQ(r.solutions.size(), 1u) << to_string(m);
    EXPECT_TRUE(full.count(*triples(r).begin())) << to_string(m);
  }
  // Method 2 tries every pair of a candidate: it answers at Exhaustive's first candidate.
  EXPECT_EQ(run(SearchMethod::Method2).solutions[0].candidate, first);
  // Ranked best first; max_solutions keeps the first candidates' solutions only.
  for (std::size_t i = 1; i < all.solutions.size(); ++i)
    EXPECT_GE(all.solutions[i - 1].score, all.solutions[i].score);
  SearchOptions one;
  one.max_solutions = 1;
  const SearchResult r1 = world().search->search(one);
  ASSERT_EQ(r1.solutions.size(), 1u);
  EXPECT_TRUE(full.count(*triples(r1).begin()));
}

TEST(SearchMethods, AnswersDependOnTheSeedOnlyNotOnTheWorkers) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  for (SearchMethod m : kMethods) {
    const SearchResult a = run(m, 1, 3), b = run(m, 2, 3), c = run(m, 3, 3);
    EXPECT_EQ(a.status, b.status);
    EXPECT_EQ(triples(a), triples(b)) << to_string(m);
    EXPECT_EQ(triples(a), triples(c)) << to_string(m);
    EXPECT_EQ(a.candidates_examined, b.candidates_examined) << to_string(m);
    ASSERT_EQ(a.funnel.size(), b.funnel.size());
    for (std::size_t i = 0; i < a.funnel.size(); ++i) {
      EXPECT_EQ(a.funnel[i].name, c.funnel[i].name);
      EXPECT_EQ(a.funnel[i].tested, c.funnel[i].tested) << a.funnel[i].name;
      EXPECT_EQ(a.funnel[i].passed, c.funnel[i].passed) << a.funnel[i].name;
      EXPECT_EQ(a.funnel[i].reasons, c.funnel[i].reasons) << a.funnel[i].name;
    }
    ASSERT_EQ(a.solutions.size(), c.solutions.size());
    for (std::size_t i = 0; i < a.solutions.size(); ++i) {
      EXPECT_EQ(a.solutions[i].q_assembly[0], c.solutions[i].q_assembly[0]);
      EXPECT_EQ(a.solutions[i].q_grasp[1], c.solutions[i].q_grasp[1]);
      EXPECT_EQ(a.solutions[i].score, c.solutions[i].score);
    }
  }
}

TEST(SearchMethods, ATinyBudgetTimesOutAndACancelledTerminationCancels) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const int n = static_cast<int>(world().search->problem().candidates.size());
  for (SearchMethod m : kMethods) {
    for (int workers : {1, 2}) {
      const SearchResult t = run(m, workers, 0, Termination(1e-9));
      EXPECT_EQ(t.status, Status::Timeout) << to_string(m);
      EXPECT_LT(t.candidates_examined, n);
      const Termination stop;
      stop.cancel();
      const SearchResult c = run(m, workers, 0, stop);
      EXPECT_EQ(c.status, Status::Cancelled) << to_string(m);
      EXPECT_EQ(c.candidates_examined, 0);
      EXPECT_TRUE(c.solutions.empty());
    }
  }
}

TEST(SearchMethods, AStopMidwayReturnsTheCandidatesSoFarAsCancelled) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  // A full run counts the polls of its stop check; a second one stops halfway through them
  // (one worker: the polls come in the same order).
  const double inf = std::numeric_limits<double>::infinity();
  auto polls = std::make_shared<std::atomic<int>>(0);
  const SearchResult all =
      run(SearchMethod::Exhaustive, 1, 0, Termination(inf, [polls] { return !++*polls; }));
  ASSERT_EQ(all.status, Status::Success);
  const int half = polls->load() / 2;
  polls->store(0);
  const Termination stop(inf, [polls, half] { return ++*polls > half; });
  const SearchResult part = run(SearchMethod::Exhaustive, 1, 0, stop);
  EXPECT_EQ(part.status, Status::Cancelled);
  EXPECT_GT(part.candidates_examined, 0);
  EXPECT_LT(part.candidates_examined, all.candidates_examined);
  const std::set<Triple> full = triples(all), some = triples(part);
  EXPECT_TRUE(std::includes(full.begin(), full.end(), some.begin(), some.end()));
}

TEST(SearchFunnel, EveryRejectionHasItsReasonAndTheTableStopsFingers) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  for (SearchMethod m : kMethods) {
    const SearchResult r = run(m, 2);
    for (const FunnelStage& s : r.funnel) {
      std::int64_t sum = 0;
      for (const auto& [why, n] : s.reasons) sum += n;
      EXPECT_EQ(sum, s.tested - s.passed) << to_string(m) << " " << s.name;
      for (std::size_t i = 1; i < s.reasons.size(); ++i)
        EXPECT_GE(s.reasons[i - 1].second, s.reasons[i].second) << s.name;  // most first
      if (s.name == "table_hand") {
        ASSERT_FALSE(s.reasons.empty());
        EXPECT_EQ(s.reasons[0].first, "fingers below the table top at grasp") << s.arm;
      }
    }
  }
}

TEST(SearchFunnel, ATinyJointStepMakesEveryStraightLineAJump) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  SearchOptions o;
  o.lines.max_joint_step = 1e-6;  // rad: any 1 mm step moves some joint more than that
  const SearchResult r = world().search->search(o);
  EXPECT_EQ(r.status, Status::Infeasible);
  EXPECT_TRUE(r.solutions.empty());
  const FunnelStage& lines = r.funnel.at(r.funnel.size() - 2);
  ASSERT_EQ(lines.name, "straight_lines");
  EXPECT_GT(lines.tested, 0);
  EXPECT_EQ(lines.passed, 0);
  // The right arm's approach is the first line checked.
  ASSERT_EQ(lines.reasons.size(), 1u);
  EXPECT_EQ(lines.reasons[0].first, "right arm: joint jump on the approach line");
  EXPECT_EQ(lines.reasons[0].second, lines.tested);
  o.lines.enabled = false;  // without the stage: the same pairs reach it, all solutions
  const SearchResult all = world().search->search(o);
  EXPECT_EQ(static_cast<std::int64_t>(all.solutions.size()), lines.tested);
  for (const FunnelStage& s : all.funnel) EXPECT_NE(s.name, "straight_lines");
}

TEST(SearchFunnel, AcceptedSolutionsPassTheMotionsOwnStraightLines) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const World& w = world();
  const SearchResult r = run(SearchMethod::Exhaustive, 2);
  ASSERT_FALSE(r.solutions.empty());
  const FunctionValidator any([](const Vector12&) { return true; });
  const std::array<const IkSolver*, 2> ik = {w.ik_right.get(), w.ik_left.get()};
  const auto q12 = [](const std::array<Vector6, 2>& q) {
    Vector12 v;
    v << q[0], q[1];
    return v;
  };
  const auto tcp = [&](const std::array<Vector6, 2>& q) {
    return std::array<Eigen::Isometry3d, 2>{w.model->fk(Arm::Right, q[0]),
                                            w.model->fk(Arm::Left, q[1])};
  };
  const std::size_t step = std::max<std::size_t>(1, r.solutions.size() / 20);
  for (std::size_t i = 0; i < r.solutions.size(); i += step) {
    const AssemblySolution& s = r.solutions[i];
    // The motion's defaults: 5 mm waypoints, 0.15 rad jumps.
    const StraightLineResult approach =
        plan_straight_line(ik, any, q12(s.q_pregrasp), tcp(s.q_grasp));
    ASSERT_EQ(approach.status, Status::Success) << approach.message;
    const std::array<Eigen::Vector3d, 2> up = {Eigen::Vector3d(0, 0, 0.05),
                                               Eigen::Vector3d(0, 0, 0.05)};
    const StraightLineResult lift = plan_straight_line(ik, any, approach.path.back(), up);
    EXPECT_EQ(lift.status, Status::Success) << lift.message;
    const StraightLineResult insert =
        plan_straight_line(ik, any, q12(s.q_preassembly), tcp(s.q_assembly));
    EXPECT_EQ(insert.status, Status::Success) << insert.message;
  }
}
