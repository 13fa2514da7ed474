// The assembly motion on the bundled Nextage: segment order, continuity, rest, limits,
// determinism, and the termination's statuses. Validity is a real geometric check (spheres at
// the link origins against a table box), keyframes come from IK.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "dualasm/core/errors.h"
#include "dualasm/kinematics/robot_model.h"
#include "dualasm/planning/assembly_motion.h"

using namespace dualasm;

namespace {

const std::string kUrdf = DUALASM_SOURCE_DIR "/urdf/nextage_open_2f85.urdf";

class LinkSpheresVsBox : public StateValidator {
 public:
  LinkSpheresVsBox(const RobotModel& model, Eigen::Vector3d lo, Eigen::Vector3d hi, double radius)
      : model_(model), lo_(lo), hi_(hi), radius_(radius) {}
  bool is_valid(const Vector12& q) const override { return describe_collision(q).empty(); }
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override {
    std::vector<Eigen::Isometry3d> poses;
    model_.link_poses(q, poses);
    std::vector<CollisionPair> out;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      if (model_.link_arm(static_cast<int>(i)) < 0) continue;
      const Eigen::Vector3d p = poses[i].translation();
      if ((p - p.cwiseMax(lo_).cwiseMin(hi_)).norm() < radius_)
        out.emplace_back(model_.links()[i].name, "table");
    }
    return out;
  }

 private:
  const RobotModel& model_;
  Eigen::Vector3d lo_, hi_;
  double radius_;
};

Vector12 initial_pose() {
  const double d[12] = {-0.6, 0, -100, 15.2, 9.4, 3.2, 0.6, 0, -100, -15.2, 9.4, -3.2};
  Vector12 q;
  for (int i = 0; i < 12; ++i) q[i] = d[i] * M_PI / 180.0;
  return q;
}

class AssemblyMotionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kUrdf)) GTEST_SKIP() << "project URDF missing";
    model_ = std::make_unique<RobotModel>(RobotModel::from_urdf_file(kUrdf));
    right_ = std::make_unique<IkSolver>(*model_, Arm::Right, 5000);
    left_ = std::make_unique<IkSolver>(*model_, Arm::Left, 5000);
    table_ = std::make_unique<LinkSpheresVsBox>(*model_, Eigen::Vector3d(0.15, -0.7, -0.25),
                                                Eigen::Vector3d(0.95, 0.7, -0.17), 0.025);
    problem_.ik = {right_.get(), left_.get()};
    for (SegmentName s : {SegmentName::ToPregrasp, SegmentName::Approach, SegmentName::Lift,
                          SegmentName::Transfer, SegmentName::Insert, SegmentName::Retreat})
      problem_.validators[s] = table_.get();
    // Parts on the table in front of each arm, hands down; then side by side in front of the
    // chest, hands facing each other, pushed 1.5 cm towards each other.
    const Eigen::Matrix3d down = Eigen::Vector3d(-1, 1, -1).asDiagonal();
    Eigen::Matrix3d side_r;
    side_r << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    side_r.transposeInPlace();  // z_tcp = +y
    const Eigen::Matrix3d mirror = Eigen::Vector3d(1, -1, 1).asDiagonal();
    const Eigen::Matrix3d side_l = mirror * side_r * mirror;
    AssemblyKeyframes& k = problem_.keyframes;
    k.q_home = initial_pose();
    k.q_pregrasp = q_at({0.40, -0.18, -0.06}, {0.40, 0.18, -0.06}, down, down);
    k.q_grasp = q_at({0.40, -0.18, -0.11}, {0.40, 0.18, -0.11}, down, down);
    k.q_lift = q_at({0.40, -0.18, -0.01}, {0.40, 0.18, -0.01}, down, down);
    k.q_preassembly = q_at({0.38, -0.10, 0.05}, {0.38, 0.10, 0.05}, side_r, side_l);
    k.q_assembly = q_at({0.38, -0.085, 0.05}, {0.38, 0.085, 0.05}, side_r, side_l);
    k.parts = {"block", "peg"};
    options_.planner.planner = PlannerType::RrtConnect;
    options_.release = true;
  }

  Vector12 q_at(const Eigen::Vector3d& pr, const Eigen::Vector3d& pl, const Eigen::Matrix3d& Rr,
                const Eigen::Matrix3d& Rl) const {
    Vector12 q = initial_pose();
    IkOptions o;
    for (Arm arm : {Arm::Right, Arm::Left}) {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = arm == Arm::Right ? Rr : Rl;
      T.translation() = arm == Arm::Right ? pr : pl;
      const IkSolver& ik = arm == Arm::Right ? *right_ : *left_;
      auto ws = ik.make_workspace();
      const Vector6 seed = q.segment<kArmDof>(arm_offset(arm));
      const IkResult r = ik.solve(T, &seed, o, *ws);
      EXPECT_TRUE(r.ok) << to_string(arm);
      q.segment<kArmDof>(arm_offset(arm)) = r.q;
    }
    return q;
  }

  Vector12 velocity_limits() const {
    Vector12 v;
    v << model_->velocity_limits(Arm::Right), model_->velocity_limits(Arm::Left);
    return v;
  }

  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<IkSolver> right_, left_;
  std::unique_ptr<LinkSpheresVsBox> table_;
  AssemblyMotionProblem problem_;
  AssemblyMotionOptions options_;
};

}  // namespace

TEST_F(AssemblyMotionTest, SegmentsInOrderJoinedAtRestWithinTheLimits) {
  const AssemblyMotionResult r = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_EQ(r.status, Status::Success) << (r.segments.empty() ? "" : r.segments.back().message);
  EXPECT_FALSE(r.failed_segment);
  const std::vector<SegmentName> order = {
      SegmentName::ToPregrasp, SegmentName::Approach, SegmentName::Close,   SegmentName::Lift,
      SegmentName::Transfer,   SegmentName::Insert,   SegmentName::Release, SegmentName::Retreat};
  ASSERT_EQ(r.segments.size(), order.size());
  ASSERT_EQ(r.spans.size(), order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    EXPECT_EQ(r.segments[i].name, order[i]) << i;
    EXPECT_EQ(r.spans[i].name, order[i]) << i;
  }
  EXPECT_EQ(r.segments[2].kind, SegmentKind::Gripper);
  EXPECT_EQ(r.segments[4].kind, SegmentKind::Plan);
  EXPECT_EQ(r.segments[5].kind, SegmentKind::Line);

  // Continuity: each segment starts where the previous ended, and the spans share a sample.
  for (std::size_t i = 1; i < r.segments.size(); ++i)
    EXPECT_LE((r.segments[i].path.front() - r.segments[i - 1].path.back()).cwiseAbs().maxCoeff(),
              1e-12)
        << to_string(r.segments[i].name);
  EXPECT_EQ(r.spans.front().first, 0);
  EXPECT_EQ(r.spans.back().last, r.trajectory.t.size() - 1);
  for (std::size_t i = 1; i < r.spans.size(); ++i)
    EXPECT_EQ(r.spans[i].first, r.spans[i - 1].last) << i;

  // At rest at the start, the end and every junction; the home pose first.
  const TimedPath& tr = r.trajectory;
  EXPECT_EQ(Vector12(tr.q.row(0).transpose()), problem_.keyframes.q_home);
  for (const SegmentSpan& s : r.spans) {
    EXPECT_EQ(tr.qd.row(s.first).cwiseAbs().maxCoeff(), 0.0) << to_string(s.name);
    EXPECT_EQ(tr.qd.row(s.last).cwiseAbs().maxCoeff(), 0.0) << to_string(s.name);
  }

  // Limits, and finite differences of the positions (independent of qd) within them.
  const Vector12 vmax = velocity_limits();
  const Vector12& amax = options_.acceleration_limits;
  ASSERT_GT(tr.t.size(), 2);
  for (Eigen::Index k = 0; k < tr.t.size(); ++k) {
    EXPECT_TRUE((tr.qd.row(k).transpose().cwiseAbs().array() <= vmax.array() * (1 + 1e-9)).all())
        << k;
    EXPECT_TRUE((tr.qdd.row(k).transpose().cwiseAbs().array() <= amax.array() * (1 + 1e-9)).all())
        << k;
    if (k == 0) continue;
    const double dt = tr.t[k] - tr.t[k - 1];
    ASSERT_GT(dt, 0.0) << k;
    const Vector12 v = (tr.q.row(k) - tr.q.row(k - 1)).transpose() / dt;
    EXPECT_TRUE((v.cwiseAbs().array() <= vmax.array() * 1.02).all()) << k;
    EXPECT_TRUE(table_->is_valid(tr.q.row(k).transpose())) << k;
  }

  // Jaws: open at the start, closed while holding, open at the end; parts attached from the
  // closing until the release.
  ASSERT_EQ(r.gripper.rows(), tr.t.size());
  EXPECT_TRUE(r.gripper.row(0).transpose().isApprox(problem_.keyframes.gripper_open));
  EXPECT_TRUE(
      r.gripper.row(r.spans[5].last).transpose().isApprox(problem_.keyframes.gripper_closed));
  EXPECT_TRUE(r.gripper.bottomRows(1).transpose().isApprox(problem_.keyframes.gripper_open));
  EXPECT_FALSE(r.attached.row(r.spans[2].first).any());
  EXPECT_TRUE(r.attached.row(r.spans[2].first + 1).all());
  EXPECT_TRUE(r.attached.row(r.spans[5].last).all());
  EXPECT_FALSE(r.attached.row(r.spans[6].first + 1).any());

  // The insertion ends at the TCP poses of q_assembly.
  const Vector12 q_end = r.segments[5].path.back();
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const int o = arm_offset(arm);
    const Eigen::Isometry3d a = model_->fk(arm, q_end.segment<kArmDof>(o));
    const Eigen::Isometry3d b = model_->fk(arm, problem_.keyframes.q_assembly.segment<kArmDof>(o));
    EXPECT_LT((a.translation() - b.translation()).norm(), 1e-5) << to_string(arm);
  }
}

TEST_F(AssemblyMotionTest, SameSeedSameTrajectoryOtherSeedOtherPlan) {
  options_.release = false;
  const AssemblyMotionResult a = plan_assembly_motion(problem_, options_, Termination(120.0));
  const AssemblyMotionResult b = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_EQ(a.status, Status::Success);
  ASSERT_EQ(b.status, Status::Success);
  ASSERT_EQ(a.trajectory.q.rows(), b.trajectory.q.rows());
  EXPECT_EQ(a.trajectory.q, b.trajectory.q);
  EXPECT_EQ(a.trajectory.t, b.trajectory.t);
  options_.planner.seed = 5;
  const AssemblyMotionResult c = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_EQ(c.status, Status::Success);
  EXPECT_NE(a.segments[0].path, c.segments[0].path) << "the seed has no effect";
}

TEST_F(AssemblyMotionTest, CancelledTerminationIsCancelled) {
  const Termination t;
  t.cancel();
  const AssemblyMotionResult r = plan_assembly_motion(problem_, options_, t);
  EXPECT_EQ(r.status, Status::Cancelled);
  ASSERT_TRUE(r.failed_segment);
  EXPECT_EQ(*r.failed_segment, SegmentName::ToPregrasp);
  EXPECT_EQ(r.trajectory.t.size(), 0);
}

TEST_F(AssemblyMotionTest, TinyBudgetTimesOut) {
  const AssemblyMotionResult r = plan_assembly_motion(problem_, options_, Termination(1e-6));
  EXPECT_EQ(r.status, Status::Timeout);
  ASSERT_TRUE(r.failed_segment);
  EXPECT_EQ(*r.failed_segment, SegmentName::ToPregrasp);
  // The per-segment budget bounds the 12-D plans the same way.
  options_.segment_time_budget = 1e-6;
  const AssemblyMotionResult s = plan_assembly_motion(problem_, options_, Termination());
  EXPECT_EQ(s.status, Status::Timeout);
}

TEST_F(AssemblyMotionTest, FailedSegmentIsNamedAndStopsTheMotion) {
  // A box on the right hand's insertion line (y -0.10 → -0.085).
  const LinkSpheresVsBox wall(*model_, Eigen::Vector3d(0.3, -0.088, 0.0),
                              Eigen::Vector3d(0.5, -0.06, 0.1), 0.01);
  problem_.validators[SegmentName::Insert] = &wall;
  const AssemblyMotionResult r = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_TRUE(r.failed_segment);
  EXPECT_EQ(*r.failed_segment, SegmentName::Insert) << r.segments.back().message;
  EXPECT_EQ(r.status, Status::Infeasible);
  EXPECT_EQ(r.segments.back().name, SegmentName::Insert);
  // A line that fails ends the motion before any 12-D plan is spent on it.
  ASSERT_EQ(r.segments.size(), 1u);
  EXPECT_NE(r.segments[0].message.find("not planned"), std::string::npos);
  EXPECT_TRUE(r.spans.empty());
  EXPECT_EQ(r.trajectory.t.size(), 0);
}

TEST_F(AssemblyMotionTest, BadInputNamesTheField) {
  problem_.validators.erase(SegmentName::Lift);
  try {
    plan_assembly_motion(problem_, options_);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("lift"), std::string::npos) << e.what();
  }
  EXPECT_EQ(segment_name_from_string("transfer"), SegmentName::Transfer);
  EXPECT_THROW(segment_name_from_string("carry"), InputError);
}

namespace {

/// The fixture's problem with the cycle: the left hand (the peg's) lets go, the right one puts
/// the block down hands-down at the candidates given, both go home.
void with_cycle(AssemblyMotionProblem& p, AssemblyMotionOptions& o, const RobotModel& model,
                const StateValidator& v, const std::vector<Eigen::Vector3d>& place_at) {
  o.release = false;
  AssemblyCycle& c = p.cycle;
  c.release = c.place = c.home = true;
  c.insert_arm = Arm::Left;
  // The block 5 cm below the right TCP of the grasp, its frame aligned with the world.
  const Eigen::Isometry3d T_grasp = model.fk(Arm::Right, p.keyframes.q_grasp.head<kArmDof>());
  Eigen::Isometry3d T_world_block = Eigen::Isometry3d::Identity();
  T_world_block.translation() = T_grasp.translation() - Eigen::Vector3d(0, 0, 0.05);
  c.T_tcp_product = T_grasp.inverse() * T_world_block;
  for (const Eigen::Vector3d& xyz : place_at) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = xyz;
    c.place_candidates.push_back({T, &v});
  }
  for (SegmentName s :
       {SegmentName::RetreatInsert, SegmentName::ToPreplace, SegmentName::PlaceDown})
    p.validators[s] = &v;
}

}  // namespace

TEST_F(AssemblyMotionTest, CycleLetsGoPlacesTheProductAtTheFirstReachableCandidateAndGoesHome) {
  // The first candidate is 3 m away (out of reach): the second is used.
  with_cycle(problem_, options_, *model_, *table_,
             {{3.0, -0.2, -0.15}, {0.45, -0.20, -0.15}, {0.40, -0.25, -0.15}});
  const AssemblyMotionResult r = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_EQ(r.status, Status::Success) << (r.segments.empty() ? "" : r.segments.back().message);
  const std::vector<SegmentName> order = {
      SegmentName::ToPregrasp,    SegmentName::Approach,      SegmentName::Close,
      SegmentName::Lift,          SegmentName::Transfer,      SegmentName::Insert,
      SegmentName::ReleaseInsert, SegmentName::RetreatInsert, SegmentName::ToPreplace,
      SegmentName::PlaceDown,     SegmentName::PlaceRelease,  SegmentName::PlaceRetreat,
      SegmentName::ToHome};
  ASSERT_EQ(r.segments.size(), order.size());
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(r.spans[i].name, order[i]) << i;
  for (std::size_t i = 1; i < r.segments.size(); ++i)
    EXPECT_LE((r.segments[i].path.front() - r.segments[i - 1].path.back()).cwiseAbs().maxCoeff(),
              1e-12)
        << to_string(r.segments[i].name);
  ASSERT_TRUE(r.place_index);
  EXPECT_EQ(*r.place_index, 1u);
  // Where place_down ended, the block is at the candidate (FK, independent of the result's).
  const Vector12 q_down = r.segments[9].path.back();
  const Eigen::Isometry3d T_block =
      model_->fk(Arm::Right, q_down.head<kArmDof>()) * problem_.cycle.T_tcp_product;
  EXPECT_LT((T_block.translation() - Eigen::Vector3d(0.45, -0.20, -0.15)).norm(), 1e-4);
  EXPECT_LT(Eigen::AngleAxisd(T_block.linear()).angle(), 1e-3);
  EXPECT_LT((T_block.translation() - r.T_world_product_placed.translation()).norm(), 1e-9);
  // The left hand opens and backs off along its -z while the right one stays put.
  const Vector12 q_ins = r.segments[5].path.back(), q_back = r.segments[7].path.back();
  const Eigen::Isometry3d L0 = model_->fk(Arm::Left, q_ins.tail<kArmDof>());
  const Eigen::Isometry3d L1 = model_->fk(Arm::Left, q_back.tail<kArmDof>());
  EXPECT_LT((L1.translation() - (L0.translation() - 0.05 * L0.linear().col(2))).norm(), 1e-4);
  EXPECT_LT((q_back.head<kArmDof>() - q_ins.head<kArmDof>()).cwiseAbs().maxCoeff(), 1e-9);
  // Jaws and attachment: the left lets go first, the right at place_release; home at the end.
  EXPECT_TRUE(r.attached(r.spans[6].first + 1, 0));
  EXPECT_FALSE(r.attached(r.spans[6].first + 1, 1));
  EXPECT_TRUE(r.attached.row(r.spans[9].last)(0));
  EXPECT_FALSE(r.attached.row(r.spans[10].first + 1).any());
  EXPECT_TRUE(r.gripper.bottomRows(1).transpose().isApprox(problem_.keyframes.gripper_open));
  EXPECT_LT(
      (r.trajectory.q.bottomRows(1).transpose() - problem_.keyframes.q_home).cwiseAbs().maxCoeff(),
      1e-9);
}

TEST_F(AssemblyMotionTest, NoReachablePlacePoseIsAnInfeasibleToPreplaceWithTheReason) {
  with_cycle(problem_, options_, *model_, *table_, {{3.0, -0.2, -0.15}, {2.0, 1.0, -0.15}});
  const AssemblyMotionResult r = plan_assembly_motion(problem_, options_, Termination(120.0));
  EXPECT_EQ(r.status, Status::Infeasible);
  ASSERT_TRUE(r.failed_segment);
  EXPECT_EQ(*r.failed_segment, SegmentName::ToPreplace);
  EXPECT_FALSE(r.place_index);
  EXPECT_NE(r.segments.back().message.find("2 out of the placing arm's reach"), std::string::npos)
      << r.segments.back().message;
  EXPECT_EQ(r.segments.size(), 1u);  // no 12-D segment was planned for nothing
  EXPECT_TRUE(r.spans.empty());
}

TEST_F(AssemblyMotionTest, CycleBadInputNamesTheField) {
  with_cycle(problem_, options_, *model_, *table_, {{0.45, -0.2, -0.15}});
  options_.release = true;
  EXPECT_THROW(plan_assembly_motion(problem_, options_), InputError);
  options_.release = false;
  problem_.cycle.release = false;
  try {
    plan_assembly_motion(problem_, options_);
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cycle.release"), std::string::npos) << e.what();
  }
  problem_.cycle.release = true;
  problem_.cycle.place_candidates[0].placed = nullptr;
  EXPECT_THROW(plan_assembly_motion(problem_, options_), InputError);
  problem_.cycle.place_candidates.clear();
  EXPECT_THROW(plan_assembly_motion(problem_, options_), InputError);
}

namespace {

/// Valid except within 1e-6 rad of one state (a goal made unreachable for one segment).
class AllBut : public StateValidator {
 public:
  AllBut(const StateValidator& inner, Vector12 q) : inner_(inner), q_(std::move(q)) {}
  bool is_valid(const Vector12& q) const override {
    return (q - q_).cwiseAbs().maxCoeff() > 1e-6 && inner_.is_valid(q);
  }
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override {
    if ((q - q_).cwiseAbs().maxCoeff() <= 1e-6) return {{"robot", "forbidden"}};
    return inner_.describe_collision(q);
  }

 private:
  const StateValidator& inner_;
  Vector12 q_;
};

void expect_same_motion(const AssemblyMotionResult& a, const AssemblyMotionResult& b) {
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.failed_segment, b.failed_segment);
  ASSERT_EQ(a.segments.size(), b.segments.size());
  for (std::size_t i = 0; i < a.segments.size(); ++i) {
    EXPECT_EQ(a.segments[i].name, b.segments[i].name) << i;
    EXPECT_EQ(a.segments[i].status, b.segments[i].status) << i;
    EXPECT_EQ(a.segments[i].path, b.segments[i].path) << to_string(a.segments[i].name);
    EXPECT_EQ(a.segments[i].message, b.segments[i].message) << i;
  }
  EXPECT_EQ(a.trajectory.q, b.trajectory.q);
  EXPECT_EQ(a.trajectory.t, b.trajectory.t);
  EXPECT_EQ(a.place_index, b.place_index);
}

}  // namespace

// Segments planned on worker threads while the sequence goes on give the very motion of one
// thread: the whole cycle, with the first place candidate failing on its way home (its
// to_home goal forbidden), so the seeds must go on as if planned in order.
TEST_F(AssemblyMotionTest, WorkersGiveTheSameMotionAsOneThread) {
  with_cycle(problem_, options_, *model_, *table_, {{0.45, -0.20, -0.15}, {0.40, -0.25, -0.15}});
  const AllBut no_home(*table_, problem_.keyframes.q_home);
  problem_.cycle.place_candidates[0].placed = &no_home;
  options_.workers = 1;
  const AssemblyMotionResult one = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_EQ(one.status, Status::Success) << one.segments.back().message;
  ASSERT_TRUE(one.place_index);
  EXPECT_EQ(*one.place_index, 1u);
  for (int workers : {2, 3}) {
    options_.workers = workers;
    expect_same_motion(one, plan_assembly_motion(problem_, options_, Termination(120.0)));
  }
}

// A failed 12-D segment ends the motion there, although the segments after it were built
// (and planned) meanwhile: the same result as one thread.
TEST_F(AssemblyMotionTest, WorkersStopAtTheFirstFailedSegment) {
  const AllBut no_pregrasp(*table_, problem_.keyframes.q_pregrasp);
  problem_.validators[SegmentName::ToPregrasp] = &no_pregrasp;
  options_.workers = 1;
  const AssemblyMotionResult one = plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_TRUE(one.failed_segment);
  EXPECT_EQ(*one.failed_segment, SegmentName::ToPregrasp);
  EXPECT_EQ(one.segments.size(), 1u);
  options_.workers = 2;
  expect_same_motion(one, plan_assembly_motion(problem_, options_, Termination(120.0)));
  // A line failing after queued (and running) 12-D segments: they are dropped either way.
  const LinkSpheresVsBox wall(*model_, Eigen::Vector3d(0.3, -0.088, 0.0),
                              Eigen::Vector3d(0.5, -0.06, 0.1), 0.01);
  problem_.validators[SegmentName::ToPregrasp] = table_.get();
  problem_.validators[SegmentName::Insert] = &wall;
  options_.workers = 1;
  const AssemblyMotionResult line_one =
      plan_assembly_motion(problem_, options_, Termination(120.0));
  ASSERT_TRUE(line_one.failed_segment);
  EXPECT_EQ(*line_one.failed_segment, SegmentName::Insert);
  options_.workers = 2;
  expect_same_motion(line_one, plan_assembly_motion(problem_, options_, Termination(120.0)));
  options_.workers = 0;
  EXPECT_THROW(plan_assembly_motion(problem_, options_), InputError);
}
