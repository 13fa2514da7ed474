#include "dualasm/assembly/handover_search.h"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "dualasm/core/errors.h"
#include "dualasm/planning/joint_path.h"
#include "dualasm/planning/state_validator.h"
#include "dualasm/planning/straight_line.h"
#include "search_util.h"

namespace dualasm {
namespace {

using Clock = std::chrono::steady_clock;

// The copies of the part in the robot scenes, by the arm that holds them.
const char* copy_name(int arm) { return arm == 0 ? "part_right" : "part_left"; }
// Where a copy lies when its hand does not hold it: far below everything.
Eigen::Isometry3d parked() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.0, 0.0, -100.0);
  return T;
}
constexpr double kSlack = 1e-6;  // m, added to bounding radii

using search_util::splitmix;
using search_util::timed;

void require_pose(const Eigen::Isometry3d& T, const std::string& what) {
  Eigen::Matrix4d M = T.matrix();
  M.row(3) << 0, 0, 0, 1;
  to_isometry(M, what, 1e-6);
}

void validate_grasps(const std::vector<PartGrasp>& grasps, const std::vector<int>& ids,
                     const std::string& what) {
  for (std::size_t g = 0; g < grasps.size(); ++g) {
    const std::string at = what + "_grasps[" + std::to_string(g) + "]";
    require_pose(grasps[g].T_part_tcp, at + ".T_part_tcp");
    if (!std::isfinite(grasps[g].width) || grasps[g].width < 0.0)
      throw InputError(at + ".width must be ≥ 0 m, got " + std::to_string(grasps[g].width));
    if (!std::isfinite(grasps[g].score)) throw InputError(at + ".score is not finite");
  }
  for (std::size_t i = 0; i < ids.size(); ++i)
    if (ids[i] < 0 || ids[i] >= static_cast<int>(grasps.size()))
      throw InputError(what + "_ids[" + std::to_string(i) + "] = " + std::to_string(ids[i]) +
                       " is not a grasp index (0.." + std::to_string(grasps.size()) + ")");
}

double joint_margin(const RobotModel& model, Arm arm, const Vector6& q) {
  const Vector6& lo = model.lower_limits(arm);
  const Vector6& hi = model.upper_limits(arm);
  double m = 1.0;
  for (int j = 0; j < kArmDof; ++j) {
    const double half = 0.5 * (hi[j] - lo[j]);
    if (half > 0) m = std::min(m, std::min(q[j] - lo[j], hi[j] - q[j]) / half);
  }
  return std::max(0.0, m);
}

/// σ_min / σ_max of the arm Jacobian, angular rows scaled by 0.3 m (as the assembly search).
double inverse_condition(IkWorkspace& ws, const Vector6& q) {
  ws.q_kdl.data = q;
  ws.jac.JntToJac(ws.q_kdl, ws.J);
  Eigen::Matrix<double, 6, 6> J = ws.J.data;
  J.bottomRows<3>() *= 0.3;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(J);
  const auto& s = svd.singularValues();
  return s[0] > 0 ? s[5] / s[0] : 0.0;
}

/// Funnel counts of one stage; reasons by text (rejections are few next to IK time).
struct Count {
  std::int64_t tested = 0, passed = 0;
  std::map<std::string, std::int64_t> why;
  bool add(bool ok, const std::string& reason, bool reasons) {
    ++tested;
    passed += ok;
    if (!ok && reasons && !reason.empty()) ++why[reason];
    return ok;
  }
  FunnelStage stage(const std::string& name, const std::string& arm) const {
    FunnelStage s{name, arm, tested, passed, {}};
    s.reasons.assign(why.begin(), why.end());  // by name, then most frequent first
    std::stable_sort(s.reasons.begin(), s.reasons.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    return s;
  }
};

const char* touch(const std::string& label) {
  return !label.empty() && label.back() == 's' ? " touch " : " touches ";
}

}  // namespace

std::uint64_t handover_ik_seed(std::uint64_t seed, int arm, int grasp, int candidate, int pose) {
  std::uint64_t h = splitmix(seed ^ 0x68616e646f766572ull);  // "handover": not the assembly's
  for (std::uint64_t v : {std::uint64_t(arm), std::uint64_t(grasp), std::uint64_t(candidate + 1),
                          std::uint64_t(pose)})
    h = splitmix(h ^ v);
  return h;
}

void HandoverProblem::validate() const {
  validate_grasps(giving_grasps, giving_ids, "giving");
  validate_grasps(receiving_grasps, receiving_ids, "receiving");
  for (std::size_t c = 0; c < candidates.size(); ++c)
    require_pose(candidates[c], "candidates[" + std::to_string(c) + "] (T_world_part)");
  if (!std::isfinite(approach_distance) || approach_distance < 0.0)
    throw InputError("approach_distance must be a finite distance ≥ 0 m, got " +
                     std::to_string(approach_distance));
  if (!std::isfinite(open_width) || open_width <= 0.0)
    throw InputError("open_width must be a finite width > 0 m, got " + std::to_string(open_width));
  if (!std::isfinite(symmetry_margin)) throw InputError("symmetry_margin is not finite");
  require_finite(q_home, "q_home");
}

// ---------------------------------------------------------------------------------- collision
HandoverCollision::HandoverCollision(
    std::shared_ptr<const RobotModel> robot, std::shared_ptr<const HandModel> hand,
    const TriangleMesh& part, const std::optional<TableBox>& table,
    const std::vector<std::pair<std::string, std::string>>& allowed)
    : hands_(nullptr, hand), both_(robot, hand), one_(robot, hand), has_table_(table) {
  if (!hand) throw InputError("hand is None: a handover needs a hand model");
  for (CollisionScene* s : {&hands_, &both_, &one_})
    if (table) s->set_table(table->top_height, table->size, table->center, table->thickness);
  hands_.add_object("part", part, Eigen::Isometry3d::Identity());
  for (CollisionScene* s : {&both_, &one_})
    for (int a = 0; a < 2; ++a) s->add_object(copy_name(a), part, parked());
  // At the handover both copies are one part, and each hand's contact with it is its grasp's.
  both_.allow(copy_name(0), copy_name(1));
  both_.allow(copy_name(0), CollisionScene::hand_name(Arm::Left));
  both_.allow(copy_name(1), CollisionScene::hand_name(Arm::Right));
  for (const auto& [a, b] : allowed)
    for (CollisionScene* s : {&both_, &one_}) s->allow(a, b);
  if (table) table_top_ = table->top_height;
  for (std::size_t i = 0; i < hand->size(); ++i) {
    const auto& m = *hand->piece_mesh(i);
    hand_radius_ =
        std::max(hand_radius_, m.sphere_center().norm() +
                                   std::abs(hand->piece(i).moves) * 0.5 * hand->max_width() +
                                   m.sphere_radius());
    labels_.push_back(hand->piece(i).moves != 0 ? "fingers" : hand->piece(i).name);
  }
  hand_radius_ += kSlack;
}

HandHit HandoverCollision::hand_vs_part(Arm arm, const Eigen::Isometry3d& T_part_tcp,
                                        double width) const {
  const HandContact c = hands_.hand_contacts(arm, width, {T_part_tcp}, {"part"})[0];
  if (!c.hit) return {};
  return {HandObstacle::PartA, c.piece, -1};
}

HandHit HandoverCollision::hand_vs_table(Arm arm, const Eigen::Isometry3d& T_world_tcp,
                                         double width) const {
  if (!has_table_ || T_world_tcp.translation().z() - hand_radius_ > table_top_) return {};
  const HandContact c = hands_.hand_contacts(arm, width, {T_world_tcp}, {"table"})[0];
  if (!c.hit) return {};
  return {HandObstacle::Table, c.piece, -1};
}

HandHit HandoverCollision::hands_hit(const Eigen::Isometry3d& T_right, double width_right,
                                     const Eigen::Isometry3d& T_left, double width_left) const {
  const double reach = 2.0 * hand_radius_;
  if ((T_right.translation() - T_left.translation()).squaredNorm() > reach * reach) return {};
  const HandPairContact c =
      hands_.hand_pair_contacts(width_right, {T_right}, width_left, {T_left})[0];
  if (!c.hit) return {};
  return {HandObstacle::OtherHand, c.piece[0], c.piece[1]};
}

bool HandoverCollision::handover_valid(const Vector12& q12,
                                       const std::array<Eigen::Isometry3d, 2>& T_tcp_part,
                                       const std::array<double, 2>& width) const {
  HeldParts held;
  for (int a = 0; a < 2; ++a) {
    held.jaw_width[a] = width[a];
    held.part[a] = HeldPart{copy_name(a), T_tcp_part[a]};
  }
  return both_.is_valid(q12, held);
}

bool HandoverCollision::held_valid(const Vector12& q12, Arm holder,
                                   const Eigen::Isometry3d& T_tcp_part, double width,
                                   double other_width) const {
  HeldParts held;
  const int h = arm_index(holder);
  held.jaw_width[h] = width;
  held.jaw_width[1 - h] = other_width;
  held.part[h] = HeldPart{copy_name(h), T_tcp_part};
  return one_.is_valid(q12, held);
}

// ---------------------------------------------------------------------------------- search
namespace {

/// Per-arm stages of one (candidate, grasp).
enum ArmStage { kTableHand, kReach, kIk, kArmStages };
const char* const kArmStageNames[kArmStages] = {"table_hand", "reach", "ik"};

/// One (candidate, grasp) of an arm; each state −1 not evaluated yet, 0 failed, 1 passed.
struct Eval {
  std::int8_t pose = -1;  ///< table hand and reach
  std::int8_t ik = -1;
  std::int8_t line = -1;  ///< receiving: the approach line; giving: the retreat line
  Vector6 q = Vector6::Zero(), q_pre = Vector6::Zero();
};

class Run {
 public:
  Run(const RobotModel& model, const std::array<const IkSolver*, 2>& ik,
      const HandoverCollision& col, const std::array<WristBound, 2>& wrist,
      const HandoverProblem& p, const HandoverOptions& o, const Termination& term)
      : model_(model), ik_(ik), col_(col), wrist_(wrist), p_(p), o_(o), term_(term) {
    give_ = arm_index(p.giving_arm);
    recv_ = 1 - give_;
    for (int a = 0; a < 2; ++a) ws_[a] = ik_[a]->make_workspace();
    pair_ok_.assign(p.giving_ids.size() * p.receiving_ids.size(), -1);
    pre_ok_.assign(p.receiving_grasps.size(), -1);
  }

  HandoverResult run() {
    const auto t0 = Clock::now();
    HandoverResult r;
    int examined = 0;
    bool stopped = false;
    for (int c = 0; c < static_cast<int>(p_.candidates.size()); ++c) {
      std::vector<HandoverSolution> found;
      if (stop_ || term_.should_stop() || !candidate(c, found)) {
        stopped = true;  // an abandoned candidate's counts and solutions are left out
        break;
      }
      ++examined;
      commit();
      for (auto& s : found) r.solutions.push_back(std::move(s));
      if (o_.max_solutions > 0 && static_cast<int>(r.solutions.size()) >= o_.max_solutions) break;
    }
    std::stable_sort(r.solutions.begin(), r.solutions.end(),
                     [](const auto& a, const auto& b) { return a.score > b.score; });
    if (o_.max_solutions > 0 && static_cast<int>(r.solutions.size()) > o_.max_solutions)
      r.solutions.resize(o_.max_solutions);
    r.candidates_examined = examined;
    r.funnel = funnel(examined, static_cast<std::int64_t>(r.solutions.size()));
    const Status why = term_.reason();
    r.status = stopped               ? (why == Status::Success ? Status::Timeout : why)
               : r.solutions.empty() ? Status::Infeasible
                                     : Status::Success;
    r.wall_time = std::chrono::duration<double>(Clock::now() - t0).count();
    r.time_ik = t_ik_;
    r.time_hand = t_hand_;
    r.time_state = t_state_;
    r.ik_calls = ik_calls_;
    return r;
  }

 private:
  // ------------------------------------------------------------------ reasons
  std::string label(int piece) const {
    const auto& l = col_.piece_labels();
    return piece >= 0 && piece < static_cast<int>(l.size()) ? l[piece] : "hand";
  }
  std::string arm_name(int a) const { return a == give_ ? "giving" : "receiving"; }
  std::string contact(const HandHit& h, int arm, const char* what, const char* at) const {
    const std::string piece = label(h.piece);
    return arm_name(arm) + " " + piece + touch(piece) + what + " at " + at;
  }
  std::string pair_contact(const HandHit& h, const char* at) const {
    // h's pieces are {right, left}; name them giving / receiving.
    const std::string pg = label(give_ == 0 ? h.piece : h.other_piece);
    const std::string pr = label(give_ == 0 ? h.other_piece : h.piece);
    return "giving " + pg + touch(pg) + "receiving " + pr + " at " + at;
  }

  // ------------------------------------------------------------------ orientation-free
  HandHit hands(const Eigen::Isometry3d& T_give, double w_give, const Eigen::Isometry3d& T_recv,
                double w_recv) const {
    return give_ == 0 ? col_.hands_hit(T_give, w_give, T_recv, w_recv)
                      : col_.hands_hit(T_recv, w_recv, T_give, w_give);
  }

  /// Whether the pair's hands clear each other at the handover (and with the giving jaw
  /// opened to let go) and the receiving pre-grasp clears the part and the giving hand. Both
  /// hands move rigidly with the part, so this is asked once per pair, in the part's frame.
  bool pair_clear(std::size_t slot, int g, int r) {
    std::int8_t& memo = pair_ok_[slot];
    if (memo >= 0) return memo > 0;
    memo = 0;
    const PartGrasp& G = p_.giving_grasps[g];
    const PartGrasp& R = p_.receiving_grasps[r];
    const double max_w = col_.hand_scene().hand()->max_width();
    HandHit h = timed(t_hand_, [&] { return hands(G.T_part_tcp, G.width, R.T_part_tcp, R.width); });
    const char* at = "handover";
    if (!h.hit() && o_.release_opening > 0) {
      h = timed(t_hand_, [&] {
        return hands(G.T_part_tcp, std::min(max_w, G.width + o_.release_opening), R.T_part_tcp,
                     R.width);
      });
      at = "release";
    }
    if (!cnt_hands_.add(!h.hit(), h.hit() ? pair_contact(h, at) : "", o_.reasons)) return false;
    const Eigen::Isometry3d T_pre = pregrasp_pose(R.T_part_tcp, p_.approach_distance);
    if (pre_ok_[r] < 0) {  // the receiving hand open at its pre-grasp vs the part
      const HandHit hp =
          timed(t_hand_, [&] { return col_.hand_vs_part(Arm(recv_), T_pre, p_.open_width); });
      pre_ok_[r] = !hp.hit();
      cnt_pre_part_.add(!hp.hit(), hp.hit() ? contact(hp, recv_, "the part", "pre-grasp") : "",
                        o_.reasons);
    }
    if (!pre_ok_[r]) return false;
    // ... and vs the giving hand, which still holds.
    const HandHit hh =
        timed(t_hand_, [&] { return hands(G.T_part_tcp, G.width, T_pre, p_.open_width); });
    if (!cnt_pre_hands_.add(!hh.hit(), hh.hit() ? pair_contact(hh, "pre-grasp") : "", o_.reasons))
      return false;
    memo = 1;
    return true;
  }

  // ------------------------------------------------------------------ per candidate
  bool stopping() {
    if (stop_) return true;
    if (++ticks_ % 256 == 0 && term_.should_stop()) stop_ = true;
    return stop_;
  }

  IkResult solve(int arm, const Eigen::Isometry3d& T, const Vector6& seed_q, std::uint64_t seed) {
    IkOptions o = o_.ik;
    o.seed = seed;
    ++ik_calls_;
    return timed(t_ik_, [&] { return ik_[arm]->solve(T, &seed_q, o, *ws_[arm]); });
  }

  std::string unreachable(int arm, const Eigen::Isometry3d& T, const char* at) const {
    if (!o_.workspace_test) return "";
    if ((T.translation() - ik_[arm]->shoulder()).norm() > ik_[arm]->reach_radius())
      return std::string("TCP beyond the arm's reach at ") + at;
    if (!wrist_[arm].admits(T)) return std::string("wrist beyond the arm's reach at ") + at;
    return "";
  }

  Vector6 home(int arm) const { return p_.q_home.segment<6>(6 * arm); }
  const PartGrasp& grasp(int arm, int g) const {
    return arm == recv_ ? p_.receiving_grasps[g] : p_.giving_grasps[g];
  }

  /// The pose-only checks of one (candidate, grasp): hand vs table, then the workspace test.
  bool pose_ok(int arm, int g, const Eigen::Isometry3d& T_world_part, Eval& e) {
    if (e.pose >= 0) return e.pose > 0;
    e.pose = 0;
    const bool recv = arm == recv_;
    const PartGrasp& G = grasp(arm, g);
    const Eigen::Isometry3d T = T_world_part * G.T_part_tcp;
    const Eigen::Isometry3d T_pre = pregrasp_pose(T, p_.approach_distance);
    auto& cnt = cand_arm_[arm];
    HandHit h = timed(t_hand_, [&] { return col_.hand_vs_table(Arm(arm), T, G.width); });
    const char* at = "handover";
    if (!h.hit() && recv) {
      h = timed(t_hand_, [&] { return col_.hand_vs_table(Arm(arm), T_pre, p_.open_width); });
      at = "pre-grasp";
    }
    if (!cnt[kTableHand].add(!h.hit(), h.hit() ? contact(h, arm, "the table", at) : "", o_.reasons))
      return false;
    std::string why = unreachable(arm, T, "handover");
    if (why.empty() && recv) why = unreachable(arm, T_pre, "pre-grasp");
    if (!cnt[kReach].add(why.empty(), why, o_.reasons)) return false;
    e.pose = 1;
    return true;
  }

  /// IK of one (candidate, grasp): giving at the handover from home; receiving at pre-grasp
  /// from home and at the grasp from there (one IK branch for the approach).
  bool ik_ok(int c, int arm, int g, const Eigen::Isometry3d& T_world_part, Eval& e) {
    if (e.ik >= 0) return e.ik > 0;
    e.ik = 0;
    const Eigen::Isometry3d T = T_world_part * grasp(arm, g).T_part_tcp;
    auto& cnt = cand_arm_[arm][kIk];
    if (arm == recv_) {
      const Eigen::Isometry3d T_pre = pregrasp_pose(T, p_.approach_distance);
      const IkResult pre = solve(arm, T_pre, home(arm), handover_ik_seed(o_.seed, arm, g, c, 1));
      IkResult at_grasp;
      if (pre.ok) at_grasp = solve(arm, T, pre.q, handover_ik_seed(o_.seed, arm, g, c, 0));
      const char* failed = !pre.ok ? "no IK at pre-grasp" : "no IK at handover";
      if (!cnt.add(pre.ok && at_grasp.ok, failed, o_.reasons)) return false;
      e.q_pre = pre.q;
      e.q = at_grasp.q;
    } else {
      const IkResult at = solve(arm, T, home(arm), handover_ik_seed(o_.seed, arm, g, c, 0));
      if (!cnt.add(at.ok, "no IK at handover", o_.reasons)) return false;
      e.q = at.q;
    }
    e.ik = 1;
    return true;
  }

  /// A straight TCP line of `arm` from q_start to T_goal (kinematics only, the other arm at
  /// home): "" when it holds (q_end gets its last configuration), "stopped" when the
  /// termination fired, else why it failed on the `name` line.
  std::string line(int arm, const Vector6& q_start, const Eigen::Isometry3d& T_goal,
                   const std::string& name, Vector6& q_end) {
    static const FunctionValidator kAnyState([](const Vector12&) { return true; });
    StraightLineOptions so;  // the motion's step and jump threshold: it predicts its lines
    so.rotation_step = 0.01;
    so.resolution = kMaxResolution;  // no collision checks between the samples
    so.ik = o_.ik;
    Vector12 q = p_.q_home;
    q.segment<kArmDof>(6 * arm) = q_start;
    std::array<Eigen::Isometry3d, 2> goal = {model_.fk(Arm::Right, q.head<kArmDof>()),
                                             model_.fk(Arm::Left, q.tail<kArmDof>())};
    goal[arm] = T_goal;
    const StraightLineResult r =
        timed(t_ik_, [&] { return plan_straight_line(ik_, kAnyState, q, goal, so, term_); });
    if (r.status == Status::Timeout || r.status == Status::Cancelled) {
      stop_ = true;
      return "stopped";
    }
    if (r.status == Status::Success) {
      q_end = r.path.back().segment<kArmDof>(6 * arm);
      return "";
    }
    return r.failure == StraightLineResult::Failure::JointJump ? "joint jump on the " + name
           : r.failure == StraightLineResult::Failure::OffLine ? "TCP off the " + name
                                                               : "no IK on the " + name;
  }

  std::array<double, 4> terms(const HandoverSolution& s, const Eigen::Isometry3d& Tg,
                              const Eigen::Isometry3d& Tr) {
    std::array<double, 4> t{};
    const double sg = p_.giving_grasps[s.giving_grasp].score;
    const double sr = p_.receiving_grasps[s.receiving_grasp].score;
    t[0] = std::clamp(0.5 * (sg + sr), 0.0, 1.0);
    double margin = 1.0, cond = 1.0;
    for (int a = 0; a < 2; ++a) {
      const Vector6 q = s.q_handover.segment<6>(6 * a);
      margin = std::min({margin, joint_margin(model_, Arm(a), q),
                         joint_margin(model_, Arm(a), s.q_pregrasp.segment<6>(6 * a))});
      cond = std::min(cond, inverse_condition(*ws_[a], q));
    }
    t[1] = margin;
    t[2] = cond;
    t[3] = std::min(1.0, (Tg.translation() - Tr.translation()).norm() / 0.2);
    return t;
  }

  /// Candidate c: every (giving, receiving) pair, each stage evaluated lazily and at most once
  /// per (candidate, grasp) or per pair; false when stopped part-way.
  bool candidate(int c, std::vector<HandoverSolution>& out) {
    const Eigen::Isometry3d& T_world_part = p_.candidates[c];
    std::vector<Eval> ev_give(p_.giving_grasps.size()), ev_recv(p_.receiving_grasps.size());
    cand_ = Pending{};
    for (int a = 0; a < 2; ++a) cand_arm_[a] = {};
    // TCP positions of every grasp at this candidate, for the symmetry prefilter.
    std::vector<double> y_give(p_.giving_grasps.size()), y_recv(p_.receiving_grasps.size());
    for (int g : p_.giving_ids)
      y_give[g] = (T_world_part * p_.giving_grasps[g].T_part_tcp).translation().y();
    for (int r : p_.receiving_ids)
      y_recv[r] = (T_world_part * p_.receiving_grasps[r].T_part_tcp).translation().y();
    const std::size_t nr = p_.receiving_ids.size();
    for (std::size_t i = 0; i < p_.giving_ids.size(); ++i) {
      const int g = p_.giving_ids[i];
      for (std::size_t j = 0; j < nr; ++j) {
        const int r = p_.receiving_ids[j];
        if (stopping()) return false;
        if (o_.symmetry_filter) {
          const double yr = give_ == 0 ? y_give[g] : y_recv[r];
          const double yl = give_ == 0 ? y_recv[r] : y_give[g];
          if (!cand_.symmetry.add(yr <= yl + p_.symmetry_margin, "right TCP left of the left TCP",
                                  o_.reasons))
            continue;
        }
        if (!pose_ok(give_, g, T_world_part, ev_give[g])) break;  // no receiving grasp helps
        if (!pose_ok(recv_, r, T_world_part, ev_recv[r])) continue;
        if (!pair_clear(i * nr + j, g, r)) continue;
        if (!ik_ok(c, give_, g, T_world_part, ev_give[g])) break;
        Eval& er = ev_recv[r];
        if (!ik_ok(c, recv_, r, T_world_part, er)) continue;
        const PartGrasp& G = p_.giving_grasps[g];
        const PartGrasp& R = p_.receiving_grasps[r];
        const Eigen::Isometry3d Tg = T_world_part * G.T_part_tcp;
        const Eigen::Isometry3d Tr = T_world_part * R.T_part_tcp;
        if (o_.approach_line) {  // receiving: pre-grasp → grasp, the line the motion takes
          if (er.line < 0) {
            const std::string why = line(recv_, er.q_pre, Tr, "approach line", er.q);
            if (stop_) return false;
            er.line = why.empty();
            cand_.line.add(why.empty(), why, o_.reasons);
          }
          if (!er.line) continue;
        }
        Eval& eg = ev_give[g];
        if (o_.retreat_distance > 0) {  // giving: back along its TCP −z once it let go
          if (eg.line < 0) {
            Vector6 q_end;
            const std::string why =
                line(give_, eg.q, pregrasp_pose(Tg, o_.retreat_distance), "retreat line", q_end);
            if (stop_) return false;
            eg.line = why.empty();
            cand_.retreat.add(why.empty(), why, o_.reasons);
          }
          if (!eg.line) break;  // no receiving grasp helps
        }
        Vector12 q;
        q.segment<6>(6 * give_) = ev_give[g].q;
        q.segment<6>(6 * recv_) = er.q;
        std::array<Eigen::Isometry3d, 2> T_tcp_part;
        std::array<double, 2> width;
        T_tcp_part[give_] = G.T_part_tcp.inverse();
        T_tcp_part[recv_] = R.T_part_tcp.inverse();
        width[give_] = G.width;
        width[recv_] = R.width;
        const bool at_handover =
            timed(t_state_, [&] { return col_.handover_valid(q, T_tcp_part, width); });
        if (!cand_.state_handover.add(at_handover, "robot collides at handover", o_.reasons))
          continue;
        Vector12 q_pre = q;
        q_pre.segment<6>(6 * recv_) = er.q_pre;
        const bool at_pre = timed(t_state_, [&] {
          return col_.held_valid(q_pre, Arm(give_), T_tcp_part[give_], G.width, p_.open_width);
        });
        if (!cand_.state_pregrasp.add(at_pre, "robot collides at the receiving pre-grasp",
                                      o_.reasons))
          continue;
        HandoverSolution s;
        s.candidate = c;
        s.T_world_part = T_world_part;
        s.giving_grasp = g;
        s.receiving_grasp = r;
        s.q_handover = q;
        s.q_pregrasp = q_pre;
        s.score_terms = terms(s, Tg, Tr);
        const ScoreWeights& w = o_.weights;
        s.score = w.grasp * s.score_terms[0] + w.joint_margin * s.score_terms[1] +
                  w.manipulability * s.score_terms[2] + w.separation * s.score_terms[3];
        out.push_back(s);
        if (o_.max_solutions > 0 && ++found_ >= static_cast<std::size_t>(o_.max_solutions))
          return true;  // enough: the rest of the search is not needed
      }
    }
    return true;
  }

  // ------------------------------------------------------------------ funnel
  struct Pending {
    Count symmetry, line, retreat, state_handover, state_pregrasp;
  };
  /// Adds the finished candidate's counts to the totals.
  void commit() {
    auto add = [](Count& to, const Count& from) {
      to.tested += from.tested;
      to.passed += from.passed;
      for (const auto& [k, v] : from.why) to.why[k] += v;
    };
    add(tot_.symmetry, cand_.symmetry);
    add(tot_.line, cand_.line);
    add(tot_.retreat, cand_.retreat);
    add(tot_.state_handover, cand_.state_handover);
    add(tot_.state_pregrasp, cand_.state_pregrasp);
    for (int a = 0; a < 2; ++a)
      for (int s = 0; s < kArmStages; ++s) add(tot_arm_[a][s], cand_arm_[a][s]);
  }

  std::vector<FunnelStage> funnel(int examined, std::int64_t solutions) const {
    std::vector<FunnelStage> f;
    const std::string give = to_string(Arm(give_)), recv = to_string(Arm(recv_));
    const auto pairs = static_cast<std::int64_t>(pair_ok_.size());
    f.push_back({"candidates", "both", examined, examined, {}});
    f.push_back({"pairs", "both", pairs, pairs, {}});
    if (o_.symmetry_filter) f.push_back(tot_.symmetry.stage("symmetry", "both"));
    for (int s : {kTableHand, kReach})
      for (int a : {give_, recv_})
        f.push_back(tot_arm_[a][s].stage(kArmStageNames[s], a == give_ ? give : recv));
    f.push_back(cnt_hands_.stage("hand_vs_hand", "both"));
    f.push_back(cnt_pre_part_.stage("pregrasp_part", recv));
    f.push_back(cnt_pre_hands_.stage("pregrasp_hands", "both"));
    for (int a : {give_, recv_})
      f.push_back(tot_arm_[a][kIk].stage("ik", a == give_ ? give : recv));
    if (o_.approach_line) f.push_back(tot_.line.stage("approach_line", recv));
    if (o_.retreat_distance > 0) f.push_back(tot_.retreat.stage("retreat_line", give));
    f.push_back(tot_.state_handover.stage("state_handover", "both"));
    f.push_back(tot_.state_pregrasp.stage("state_pregrasp", "both"));
    f.push_back({"solutions", "both", solutions, solutions, {}});
    return f;
  }

  const RobotModel& model_;
  const std::array<const IkSolver*, 2>& ik_;
  const HandoverCollision& col_;
  const std::array<WristBound, 2>& wrist_;
  const HandoverProblem& p_;
  const HandoverOptions& o_;
  const Termination& term_;
  int give_ = 0, recv_ = 1;
  std::array<std::unique_ptr<IkWorkspace>, 2> ws_;
  /// Orientation-free checks, memoised for the whole search: per pair (position in
  /// giving_ids × position in receiving_ids) and per receiving grasp (its pre-grasp vs the part).
  std::vector<std::int8_t> pair_ok_, pre_ok_;
  Count cnt_hands_, cnt_pre_part_, cnt_pre_hands_;
  Pending cand_, tot_;
  std::array<std::array<Count, kArmStages>, 2> cand_arm_{}, tot_arm_{};
  bool stop_ = false;
  std::size_t found_ = 0;  ///< solutions so far
  int ticks_ = 0;
  double t_ik_ = 0, t_hand_ = 0, t_state_ = 0;
  std::int64_t ik_calls_ = 0;
};

}  // namespace

HandoverSearch::HandoverSearch(const RobotModel& model, const IkSolver& ik_right,
                               const IkSolver& ik_left, const HandoverCollision& collision)
    : model_(&model),
      ik_{&ik_right, &ik_left},
      collision_(&collision),
      wrist_{arm_wrist_bound(model, Arm::Right), arm_wrist_bound(model, Arm::Left)} {
  if (&ik_right.model() != &model || &ik_left.model() != &model)
    throw InputError("HandoverSearch: the IK solvers must be built on the search's robot model");
  if (ik_right.arm() != Arm::Right || ik_left.arm() != Arm::Left)
    throw InputError("HandoverSearch: ik_right / ik_left must solve the right / left arm");
}

HandoverResult HandoverSearch::search(const HandoverProblem& problem,
                                      const HandoverOptions& options,
                                      const Termination& termination) const {
  problem.validate();
  if (options.max_solutions < 0)
    throw InputError("max_solutions must be ≥ 0 (0 = all), got " +
                     std::to_string(options.max_solutions));
  if (options.ik.max_attempts < 1)
    throw InputError("ik max_attempts must be ≥ 1, got " + std::to_string(options.ik.max_attempts));
  if (!(options.retreat_distance >= 0) || !(options.retreat_distance <= 0.5))
    throw InputError("retreat_distance must be in 0..0.5 m, got " +
                     std::to_string(options.retreat_distance));
  if (!(options.release_opening >= 0) || !(options.release_opening <= 0.5))
    throw InputError("release_opening must be in 0..0.5 m, got " +
                     std::to_string(options.release_opening));
  Run run(*model_, ik_, *collision_, wrist_, problem, options, termination);
  return run.run();
}

}  // namespace dualasm
