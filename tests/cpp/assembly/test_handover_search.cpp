// The handover-pose search on the bundled peg-and-hole block (its grasps and candidate poses
// from search_fixture_peg_hole.txt, part A): every solution holds when asked again one query
// at a time (FK of both arms at T_world_part · T_part_tcp, the receiving pre-grasp, the hands
// apart, both full states valid); the same seed gives the same answer; empty grasp lists give
// Infeasible with a funnel; a bad grasp id throws InputError naming it; a cancelled
// termination gives Cancelled.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "dualasm/assembly/handover_search.h"
#include "dualasm/collision/hand_model.h"
#include "dualasm/core/errors.h"

using namespace dualasm;

namespace {

const std::string kData = DUALASM_SOURCE_DIR;
const std::string kUrdf = kData + "/urdf/nextage_open_2f85.urdf";
const std::string kFixture = kData + "/tests/cpp/assembly/search_fixture_peg_hole.txt";

Eigen::Isometry3d pose_of(const std::vector<double>& v) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = v.at(4 * r + c);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M;
  return T;
}

struct World {
  std::shared_ptr<const RobotModel> model;
  std::unique_ptr<IkSolver> ik_right, ik_left;
  std::unique_ptr<HandoverCollision> collision;
  std::unique_ptr<HandoverSearch> search;
  HandoverProblem problem;  // giving arm right, every grasp both ways
};

const World& world() {
  static const World w = [] {
    World w;
    TableBox table;
    std::vector<std::pair<std::string, std::string>> allowed;
    HandoverProblem& p = w.problem;
    std::ifstream in(kFixture);
    for (std::string line; std::getline(in, line);) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream s(line);
      std::string key;
      s >> key;
      if (key == "allowed") {
        std::string a, b;
        s >> a >> b;
        allowed.emplace_back(a, b);
        continue;
      }
      std::vector<double> v;
      for (double x; s >> x;) v.push_back(x);
      if (key == "table") {
        table.top_height = v[0];
        table.size = {v[1], v[2]};
        table.center = {v[3], v[4]};
        table.thickness = v[5];
      }
      if (key == "q_home")
        for (int i = 0; i < 12; ++i) p.q_home[i] = v[i];
      if (key == "candidate") p.candidates.push_back(pose_of(v));
      if (key == "grasp_A") p.giving_grasps.push_back({pose_of(v), v.at(16), v.at(17)});
    }
    p.receiving_grasps = p.giving_grasps;
    for (int g = 0; g < static_cast<int>(p.giving_grasps.size()); ++g) {
      p.giving_ids.push_back(g);
      p.receiving_ids.push_back(g);
    }
    RobotModelOptions o;
    o.held_joints = {{"CHEST_JOINT0", 0.0}, {"HEAD_JOINT0", 0.0}, {"HEAD_JOINT1", 0.0}};
    w.model = std::make_shared<const RobotModel>(RobotModel::from_urdf_file(kUrdf, o));
    w.ik_right = std::make_unique<IkSolver>(*w.model, Arm::Right);
    w.ik_left = std::make_unique<IkSolver>(*w.model, Arm::Left);
    const std::string dir = kData + "/meshes/robotiq_2f85/";
    std::vector<HandPiece> pieces = {
        {"coupling", load_mesh(dir + "coupling.stl"), 0, false},
        {"palm", load_mesh(dir + "palm.stl"), 0, false},
        {"finger_pos", load_mesh(dir + "finger.stl"), +1, false},
        {"finger_neg", load_mesh(dir + "finger.stl"), -1, true},
    };
    auto hand = std::make_shared<HandModel>("robotiq_2f85", std::move(pieces), 0.085);
    w.collision = std::make_unique<HandoverCollision>(
        w.model, hand, load_mesh(kData + "/meshes/parts/peg_hole/block.stl"), table, allowed);
    w.search = std::make_unique<HandoverSearch>(*w.model, *w.ik_right, *w.ik_left, *w.collision);
    return w;
  }();
  return w;
}

bool have_data() { return std::filesystem::exists(kUrdf) && std::filesystem::exists(kFixture); }

void expect_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const char* what) {
  EXPECT_LT((a.translation() - b.translation()).norm(), 1e-4) << what;
  const double angle = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
  EXPECT_LT(angle, 1e-3) << what;
}

HandoverOptions options(std::uint64_t seed = 0) {
  HandoverOptions o;
  o.seed = seed;
  o.max_solutions = 8;
  return o;
}

}  // namespace

TEST(HandoverSearch, EverySolutionPassesItsChecksAskedAgain) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const World& w = world();
  for (Arm giving : {Arm::Right, Arm::Left}) {
    HandoverProblem p = w.problem;
    p.giving_arm = giving;
    const HandoverResult r = w.search->search(p, options());
    ASSERT_EQ(r.status, Status::Success) << to_string(giving);
    ASSERT_EQ(r.solutions.size(), 8u);
    const int ga = arm_index(giving), ra = 1 - ga;
    for (const HandoverSolution& s : r.solutions) {
      const PartGrasp& G = p.giving_grasps[s.giving_grasp];
      const PartGrasp& R = p.receiving_grasps[s.receiving_grasp];
      const Eigen::Isometry3d Tg = s.T_world_part * G.T_part_tcp;
      const Eigen::Isometry3d Tr = s.T_world_part * R.T_part_tcp;
      expect_pose(w.model->fk(Arm(ga), s.q_handover.segment<6>(6 * ga)), Tg, "giving TCP");
      expect_pose(w.model->fk(Arm(ra), s.q_handover.segment<6>(6 * ra)), Tr, "receiving TCP");
      expect_pose(w.model->fk(Arm(ra), s.q_pregrasp.segment<6>(6 * ra)),
                  pregrasp_pose(Tr, p.approach_distance), "receiving pre-grasp");
      EXPECT_EQ(s.q_pregrasp.segment<6>(6 * ga), s.q_handover.segment<6>(6 * ga));
      const Eigen::Isometry3d& Tright = ga == 0 ? Tg : Tr;
      const Eigen::Isometry3d& Tleft = ga == 0 ? Tr : Tg;
      const double wright = ga == 0 ? G.width : R.width, wleft = ga == 0 ? R.width : G.width;
      EXPECT_FALSE(w.collision->hands_hit(Tright, wright, Tleft, wleft).hit());
      std::array<Eigen::Isometry3d, 2> T_tcp_part;
      T_tcp_part[ga] = G.T_part_tcp.inverse();
      T_tcp_part[ra] = R.T_part_tcp.inverse();
      std::array<double, 2> width;
      width[ga] = G.width;
      width[ra] = R.width;
      EXPECT_TRUE(w.collision->handover_valid(s.q_handover, T_tcp_part, width));
      EXPECT_TRUE(
          w.collision->held_valid(s.q_pregrasp, giving, T_tcp_part[ga], G.width, p.open_width));
      EXPECT_FALSE(w.collision
                       ->hand_vs_part(Arm(ra), pregrasp_pose(R.T_part_tcp, p.approach_distance),
                                      p.open_width)
                       .hit());
    }
    EXPECT_EQ(r.funnel.front().name, "candidates");
    EXPECT_EQ(r.funnel.back().name, "solutions");
    EXPECT_EQ(r.funnel.back().passed, 8);
  }
}

TEST(HandoverSearch, SameSeedSameAnswer) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const World& w = world();
  HandoverProblem p = w.problem;
  p.candidates.resize(6);
  HandoverOptions o = options(11);
  o.max_solutions = 0;
  const HandoverResult a = w.search->search(p, o), b = w.search->search(p, o);
  ASSERT_EQ(a.solutions.size(), b.solutions.size());
  ASSERT_GT(a.solutions.size(), 1u);
  for (std::size_t i = 0; i < a.solutions.size(); ++i) {
    EXPECT_EQ(a.solutions[i].candidate, b.solutions[i].candidate);
    EXPECT_EQ(a.solutions[i].giving_grasp, b.solutions[i].giving_grasp);
    EXPECT_EQ(a.solutions[i].receiving_grasp, b.solutions[i].receiving_grasp);
    EXPECT_EQ(a.solutions[i].q_handover, b.solutions[i].q_handover);
  }
  ASSERT_EQ(a.funnel.size(), b.funnel.size());
  for (std::size_t i = 0; i < a.funnel.size(); ++i) {
    EXPECT_EQ(a.funnel[i].tested, b.funnel[i].tested) << a.funnel[i].name;
    EXPECT_EQ(a.funnel[i].passed, b.funnel[i].passed) << a.funnel[i].name;
  }
}

TEST(HandoverSearch, EmptyListsAreInfeasibleAndBadIdsThrow) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const World& w = world();
  HandoverProblem p = w.problem;
  p.receiving_ids.clear();
  const HandoverResult r = w.search->search(p, options());
  EXPECT_EQ(r.status, Status::Infeasible);
  EXPECT_TRUE(r.solutions.empty());
  EXPECT_EQ(r.candidates_examined, static_cast<int>(p.candidates.size()));
  p = w.problem;
  p.giving_ids = {0, 100000};
  try {
    w.search->search(p, options());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("giving_ids[1]"), std::string::npos) << e.what();
  }
}

TEST(HandoverSearch, CancelledTerminationStops) {
  if (!have_data()) GTEST_SKIP() << "URDF or fixture missing";
  const World& w = world();
  Termination t;
  t.cancel();
  HandoverOptions o = options();
  o.max_solutions = 0;
  const HandoverResult r = w.search->search(w.problem, o, t);
  EXPECT_EQ(r.status, Status::Cancelled);
  EXPECT_EQ(r.candidates_examined, 0);
}
