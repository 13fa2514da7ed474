#include "search_core.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "dualasm/core/parallel.h"
#include "dualasm/planning/straight_line.h"
#include "search_util.h"

namespace dualasm::search_detail {

namespace {

constexpr const char* kArmStageNames[kArmStageCount] = {
    "grasps",        "table_hand",       "table_reach", "table_ik",      "assembly_reach",
    "assembly_hand", "preassembly_hand", "assembly_ik", "preassembly_ik"};
constexpr const char* kPairStageNames[kPairStageCount] = {
    "pairs", "symmetry", "hand_vs_hand", "state_assembly", "state_table", "straight_lines"};
constexpr const char* kLineNames[kLineSegmentCount] = {"approach", "lift", "insert", "retreat"};

using search_util::splitmix;
using search_util::timed;

double normalised_joint_margin(const RobotModel& model, Arm arm, const Vector6& q) {
  const Vector6& lo = model.lower_limits(arm);
  const Vector6& hi = model.upper_limits(arm);
  double m = 1.0;
  for (int j = 0; j < kArmDof; ++j) {
    const double half = 0.5 * (hi[j] - lo[j]);
    if (half <= 0) continue;
    m = std::min(m, std::min(q[j] - lo[j], hi[j] - q[j]) / half);
  }
  return std::max(0.0, m);
}

/// σ_min / σ_max of the Jacobian, angular rows scaled by 0.3 m to match the linear ones.
double inverse_condition(IkWorkspace& ws, const Vector6& q) {
  ws.q_kdl.data = q;
  ws.jac.JntToJac(ws.q_kdl, ws.J);
  Eigen::Matrix<double, 6, 6> J = ws.J.data;
  J.bottomRows<3>() *= 0.3;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(J);
  const auto& s = svd.singularValues();
  return s[0] > 0 ? s[5] / s[0] : 0.0;
}

/// Each stage is evaluated at most once per (candidate, arm, grasp) and counted then, with
/// its reason: `check` returns kPass or why it failed.
template <class Check>
bool once(std::int8_t& memo, Cand& k, int arm, ArmStage stage, Check&& check) {
  if (memo < 0) {
    const Why why = check();
    memo = why == kPass;
    k.cnt->arm[arm][stage].add(why == kPass, k.reasons ? why : kPass);
  }
  return memo > 0;
}

const char* const kPoseNames[kPoseCount] = {"grasp", "pre-grasp", "assembly", "pre-assembly",
                                            "mid-insertion"};
/// m between the hand checks along the insertion (pre-assembly and assembly excluded).
constexpr double kInsertionCheckStep = 0.01;

int other_index(int part) { return 1 - part; }

}  // namespace

void Counters::operator+=(const Counters& o) {
  side += o.side;
  for (int a = 0; a < 2; ++a)
    for (int s = 0; s < kArmStageCount; ++s) arm[a][s] += o.arm[a][s];
  for (int s = 0; s < kPairStageCount; ++s) pair[s] += o.pair[s];
  solutions += o.solutions;
}

std::uint64_t key_seed(std::uint64_t seed, int arm, int part, int grasp, int candidate, int what) {
  std::uint64_t h = splitmix(seed);
  for (std::uint64_t v : {std::uint64_t(arm), std::uint64_t(part), std::uint64_t(grasp),
                          std::uint64_t(candidate + 1), std::uint64_t(what)})
    h = splitmix(h ^ v);
  return h;
}

// ---------------------------------------------------------------------------------- set-up
SearchCore::SearchCore(const AssemblySearch& search, const RobotModel& model,
                       std::array<const IkSolver*, 2> ik, const AssemblyCollision& col,
                       const SearchOptions& opt, const Termination& termination,
                       const SearchStrategy& strategy)
    : p_(search.problem()),
      model_(model),
      ik_(ik),
      col_(col),
      opt_(opt),
      term_(termination),
      strategy_(strategy),
      wrist_{search.wrist_bound(Arm::Right), search.wrist_bound(Arm::Left)} {
  start_ = Clock::now();
  if (opt.candidate_order.empty()) {
    order_.resize(p_.candidates.size());
    for (std::size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int>(i);
  } else {
    order_ = opt.candidate_order;
  }
  const int nc = static_cast<int>(order_.size());
  const int na = static_cast<int>(p_.arm_for_A.size());
  total_ = nc * na;
  for (int arm = 0; arm < 2; ++arm)
    for (int part = 0; part < 2; ++part)
      table_[arm][part] = std::make_unique<TableEntry[]>(p_.grasps[part].size());
  for (int a = 0; a < na; ++a) {
    const std::size_t n = p_.grasps[0].size() * p_.grasps[1].size();
    pair_table_[a] = std::make_unique<std::atomic<std::int8_t>[]>(n);
    hands_table_[a] = std::make_unique<std::atomic<std::int8_t>[]>(n);
    pair_why_[a] = std::make_unique<Why[]>(n);
    hands_why_[a] = std::make_unique<Why[]>(n);
    for (std::size_t i = 0; i < n; ++i) {
      pair_table_[a][i].store(-1);
      hands_table_[a][i].store(-1);
    }
  }
  for (Arm a : p_.arm_for_A)
    for (int arm = 0; arm < 2; ++arm) {
      const int part = (arm == arm_index(a)) ? 0 : 1;
      for (int g = 0; g < static_cast<int>(p_.grasps[part].size()); ++g)
        items_.push_back({arm, part, g});
    }
  rel_ = candidate_poses(p_, Eigen::Isometry3d::Identity());
  for (const std::string& l : col.hand_piece_labels()) {
    const auto it = std::find(labels_.begin(), labels_.end(), l);
    piece_label_.push_back(static_cast<int>(it - labels_.begin()));
    if (it == labels_.end()) labels_.push_back(l);
  }
  labels_.push_back("hand");  // a piece the collision model does not name
  counters_.resize(total_);
  solutions_.resize(total_);
  done_.assign(total_, 0);
  limit_.store(total_);
}

Worker SearchCore::make_worker() const {
  Worker w;
  for (int a = 0; a < 2; ++a) w.ws[a] = ik_[a]->make_workspace();
  return w;
}

SearchResult SearchCore::run() {
  const int workers = std::max(1, std::min(opt_.workers, std::max(1, total_)));
  std::vector<Worker> w;
  w.reserve(workers);
  for (int i = 0; i < workers; ++i) {
    w.push_back(make_worker());
    w.back().main_thread = i == 0;  // for_each_worker runs worker 0 on the calling thread
  }
  for_each_worker(workers, [&](int i) { strategy_.prepare(*this, w[i]); });
  for_each_worker(workers, [&](int i) { loop(w[i]); });
  return collect(w);
}

// ---------------------------------------------------------------------------------- scheduling
/// Only the calling thread asks the termination itself: its stop check may need that thread
/// (a binding's Ctrl-C check); the others read the deadline. The first reason wins.
void SearchCore::poll(const Worker& w) {
  if (stopping()) return;
  const Status why = w.main_thread                      ? term_.reason()
                     : Clock::now() >= term_.deadline() ? Status::Timeout
                                                        : Status::Success;
  if (why == Status::Success) return;
  int none = static_cast<int>(Status::Success);
  reason_.compare_exchange_strong(none, static_cast<int>(why));
  stop_.store(true);
}

bool SearchCore::abandon(Cand& k, const Worker& w) {
  if (++k.ticks % 64 == 0) poll(w);
  return stopping() || k.index > limit_.load();
}

bool SearchCore::next_item(std::array<int, 3>& item) {
  const int i = next_item_.fetch_add(1);
  if (i >= static_cast<int>(items_.size())) return false;
  item = items_[static_cast<std::size_t>(i)];
  return true;
}

void SearchCore::loop(Worker& w) {
  for (;;) {
    poll(w);
    if (stopping()) return;
    const int c = next_.fetch_add(1);
    if (c >= total_ || c > limit_.load()) return;
    if (run_one(w, c)) finish(c);
  }
}

/// Marks candidate c complete and moves the stop limit when the answer is known.
void SearchCore::finish(int c) {
  std::lock_guard<std::mutex> lock(mu_);
  done_[c] = 1;
  if (strategy_.first_solution_only()) {
    if (!solutions_[c].empty() && c < limit_.load()) limit_.store(c);
    return;
  }
  while (prefix_ < total_ && done_[prefix_]) {
    found_ += static_cast<std::int64_t>(solutions_[prefix_].size());
    ++prefix_;
    if (opt_.max_solutions > 0 && found_ >= opt_.max_solutions) {
      limit_.store(std::min(limit_.load(), prefix_ - 1));
      break;
    }
  }
}

/// Candidate c: the side constraint, then the strategy; false when it was abandoned.
bool SearchCore::run_one(Worker& w, int c) {
  const int na = static_cast<int>(p_.arm_for_A.size());
  Cand k;
  k.index = c;
  k.orientation = order_[c / na];
  k.arm_for_A = p_.arm_for_A[c % na];
  k.part = k.arm_for_A == Arm::Right ? std::array<int, 2>{0, 1} : std::array<int, 2>{1, 0};
  k.poses = candidate_poses(p_, p_.candidates[k.orientation]);
  k.cnt = &counters_[c];
  k.reasons = opt_.reasons;
  if (opt_.side_constraint) {
    Why why = kPass;
    for (int a = 0; a < 2 && why == kPass; ++a) {
      const int part = k.part[a];
      if (!side_ok(Arm(a), k.poses.T_world_assembly[part] * p_.center[part], p_.side_margin))
        why = static_cast<Why>(kSideBase + a);
    }
    const bool ok = why == kPass;
    k.cnt->side.add(ok, opt_.reasons ? why : kPass);
    if (!ok) return true;
  }
  for (int a = 0; a < 2; ++a) k.eval[a].assign(p_.grasps[k.part[a]].size(), GraspEval{});
  std::vector<AssemblySolution>& out = solutions_[c];
  const bool complete = strategy_.run_candidate(*this, w, k, out);
  k.cnt->solutions = static_cast<std::int64_t>(out.size());
  return complete;
}

// ---------------------------------------------------------------------------------- geometry
Eigen::Isometry3d SearchCore::tcp_asm(const Cand& k, int arm, int g) const {
  return k.poses.T_world_assembly[k.part[arm]] * grasp(k, arm, g).T_part_tcp;
}
Eigen::Isometry3d SearchCore::tcp_preasm(const Cand& k, int arm, int g) const {
  return k.poses.T_world_preassembly[k.part[arm]] * grasp(k, arm, g).T_part_tcp;
}
Eigen::Isometry3d SearchCore::tcp_on_table(int part, int g) const {
  return p_.T_world_table[part] * p_.grasps[part][g].T_part_tcp;
}

Why SearchCore::unreachable(int arm, const Eigen::Isometry3d& T, Pose pose) const {
  if (!opt_.workspace_test) return kPass;
  if ((T.translation() - ik_[arm]->shoulder()).norm() > ik_[arm]->reach_radius())
    return static_cast<Why>(kReachBase + 2 * pose);
  return wrist_[arm].admits(T) ? kPass : static_cast<Why>(kReachBase + 2 * pose + 1);
}

IkResult SearchCore::solve(Worker& w, int arm, const Eigen::Isometry3d& T, const Vector6& seed_q,
                           std::uint64_t seed) const {
  IkOptions o = opt_.ik;
  o.seed = seed;
  ++w.ik_calls;
  return timed(w.t_ik, [&] { return ik_[arm]->solve(T, &seed_q, o, *w.ws[arm]); });
}

// ---------------------------------------------------------------------------------- table work
// What does not depend on the candidate, once per (arm, part, grasp) for the whole search.

/// Hand at grasp (jaw holding) and pre-grasp (jaw open) vs the table and the parts there.
const TableEntry& SearchCore::table_hand_entry(Worker& w, int arm, int part, int g) {
  TableEntry& t = table_[arm][part][g];
  std::call_once(t.hand_once, [&] {
    const PartGrasp& gr = p_.grasps[part][g];
    const Eigen::Isometry3d T = tcp_on_table(part, g);
    HandObstacles at_grasp;  // fingers on the part: not against the part itself
    at_grasp.table = true;
    at_grasp.parts[other_index(part)] = &p_.T_world_table[other_index(part)];
    HandObstacles at_pre = at_grasp;
    at_pre.parts[part] = &p_.T_world_table[part];
    t.hand_why = timed(w.t_hand, [&] {
      const Why why = contact_why(col_.hand_hit(Arm(arm), T, gr.width, at_grasp), part, kAtGrasp);
      if (why != kPass) return why;
      return contact_why(
          col_.hand_hit(Arm(arm), pregrasp_pose(T, p_.approach_distance), p_.open_width, at_pre),
          part, kAtPregrasp);
    });
    t.hand_ok = t.hand_why == kPass;
  });
  return t;
}

Why SearchCore::table_unreachable(int arm, int part, int g) const {
  const Eigen::Isometry3d T = tcp_on_table(part, g);
  const Why why = unreachable(arm, T, kAtGrasp);
  return why != kPass ? why : unreachable(arm, pregrasp_pose(T, p_.approach_distance), kAtPregrasp);
}

/// IK at pre-grasp (seeded from home) and grasp (seeded from the pre-grasp solution).
const TableEntry& SearchCore::table_ik_entry(Worker& w, int arm, int part, int g) {
  TableEntry& t = table_[arm][part][g];
  std::call_once(t.ik_once, [&] {
    const Eigen::Isometry3d T = tcp_on_table(part, g);
    const IkResult pre = solve(w, arm, pregrasp_pose(T, p_.approach_distance), home(arm),
                               key_seed(opt_.seed, arm, part, g, -1, 0));
    t.ik_why = kIkBase + kAtPregrasp;
    if (!pre.ok) return;
    const IkResult gr = solve(w, arm, T, pre.q, key_seed(opt_.seed, arm, part, g, -1, 1));
    t.ik_why = kIkBase + kAtGrasp;
    if (!gr.ok) return;
    t.ik_why = kPass;
    t.ik_ok = true;
    t.q_pregrasp = pre.q;
    t.q_grasp = gr.q;
  });
  return t;
}

/// The hand vs the other part at assembly and pre-assembly: both parts move rigidly with the
/// candidate, so this is asked once, in A's frame (rel_).
const TableEntry& SearchCore::other_part_entry(Worker& w, int arm, int part, int g) {
  const int o = other_index(part);
  TableEntry& t = table_[arm][part][g];
  std::call_once(t.other_once, [&] {
    const PartGrasp& gr = p_.grasps[part][g];
    HandObstacles at_asm, at_pre;
    at_asm.parts[o] = &rel_.T_world_assembly[o];
    at_pre.parts[o] = &rel_.T_world_preassembly[o];
    timed(w.t_hand, [&] {
      t.asm_other_why = contact_why(
          col_.hand_hit(Arm(arm), rel_.T_world_assembly[part] * gr.T_part_tcp, gr.width, at_asm),
          part, kAtAssembly);
      t.preasm_other_why = contact_why(
          col_.hand_hit(Arm(arm), rel_.T_world_preassembly[part] * gr.T_part_tcp, gr.width, at_pre),
          part, kAtPreassembly);
      if (t.asm_other_why == kPass && t.preasm_other_why == kPass)
        t.preasm_other_why = inserting_other_why(arm, part, gr, o);
      t.asm_other_ok = t.asm_other_why == kPass;
      t.preasm_other_ok = t.preasm_other_why == kPass;
      return 0;
    });
  });
  return t;
}

Why SearchCore::inserting_other_why(int arm, int part, const PartGrasp& grasp, int o) const {
  // The checks at both ends miss a hand that the moving part sweeps through on the way in.
  const Eigen::Vector3d back =
      rel_.T_world_preassembly[1].translation() - rel_.T_world_assembly[1].translation();
  const int steps = static_cast<int>(std::ceil(back.norm() / kInsertionCheckStep));
  for (int i = 1; i < steps; ++i) {
    std::array<Eigen::Isometry3d, 2> T = rel_.T_world_assembly;
    T[1].translation() += (static_cast<double>(i) / steps) * back;
    HandObstacles obs;
    obs.parts[o] = &T[static_cast<std::size_t>(o)];
    const Why why =
        contact_why(col_.hand_hit(Arm(arm), T[static_cast<std::size_t>(part)] * grasp.T_part_tcp,
                                  grasp.width, obs),
                    part, kInserting);
    if (why != kPass) return why;
  }
  return kPass;
}

// ---------------------------------------------------------------------------------- per grasp
bool SearchCore::table_hand(Worker& w, Cand& k, int arm, int g) {
  return once(k.eval[arm][g].table_hand, k, arm, kTableHand,
              [&] { return table_hand_entry(w, arm, k.part[arm], g).hand_why; });
}

bool SearchCore::table_reach(Cand& k, int arm, int g) {
  return once(k.eval[arm][g].table_reach, k, arm, kTableReach,
              [&] { return table_unreachable(arm, k.part[arm], g); });
}

bool SearchCore::table_ik(Worker& w, Cand& k, int arm, int g) {
  return once(k.eval[arm][g].table_ik, k, arm, kTableIk,
              [&] { return table_ik_entry(w, arm, k.part[arm], g).ik_why; });
}

bool SearchCore::asm_reach(Cand& k, int arm, int g) {
  return once(k.eval[arm][g].asm_reach, k, arm, kAssemblyReach, [&] {
    const Why why = unreachable(arm, tcp_asm(k, arm, g), kAtAssembly);
    return why != kPass ? why : unreachable(arm, tcp_preasm(k, arm, g), kAtPreassembly);
  });
}

Why SearchCore::hand_vs_table(Worker& w, int arm, const Eigen::Isometry3d& T, double width,
                              Pose pose) const {
  HandObstacles obs;
  obs.table = true;
  return timed(w.t_hand,
               [&] { return contact_why(col_.hand_hit(Arm(arm), T, width, obs), -1, pose); });
}

bool SearchCore::asm_hand(Worker& w, Cand& k, int arm, int g) {
  return once(k.eval[arm][g].asm_hand, k, arm, kAssemblyHand, [&] {
    const Why why = other_part_entry(w, arm, k.part[arm], g).asm_other_why;
    return why != kPass
               ? why
               : hand_vs_table(w, arm, tcp_asm(k, arm, g), grasp(k, arm, g).width, kAtAssembly);
  });
}

bool SearchCore::preasm_hand(Worker& w, Cand& k, int arm, int g) {
  return once(k.eval[arm][g].preasm_hand, k, arm, kPreassemblyHand, [&] {
    const Why why = other_part_entry(w, arm, k.part[arm], g).preasm_other_why;
    return why != kPass ? why
                        : hand_vs_table(w, arm, tcp_preasm(k, arm, g), grasp(k, arm, g).width,
                                        kAtPreassembly);
  });
}

bool SearchCore::asm_ik(Worker& w, Cand& k, int arm, int g) {
  GraspEval& e = k.eval[arm][g];
  return once(e.asm_ik, k, arm, kAssemblyIk, [&]() -> Why {
    const IkResult r = solve(w, arm, tcp_asm(k, arm, g), home(arm),
                             key_seed(opt_.seed, arm, k.part[arm], g, k.orientation, 2));
    if (r.ok) e.q_asm = r.q;
    return r.ok ? kPass : kIkBase + kAtAssembly;
  });
}

bool SearchCore::preasm_ik(Worker& w, Cand& k, int arm, int g) {
  GraspEval& e = k.eval[arm][g];
  return once(e.preasm_ik, k, arm, kPreassemblyIk, [&]() -> Why {
    if (k.part[arm] == part_index(Part::A)) {
      e.q_preasm = e.q_asm;  // A does not move between pre-assembly and assembly
      return kPass;
    }
    const IkResult r = solve(w, arm, tcp_preasm(k, arm, g), e.q_asm,
                             key_seed(opt_.seed, arm, k.part[arm], g, k.orientation, 3));
    if (r.ok) e.q_preasm = r.q;
    return r.ok ? kPass : kIkBase + kAtPreassembly;
  });
}

// ---------------------------------------------------------------------------------- pairs
bool SearchCore::pair_poses_ok(Worker& w, Cand& k, int gr, int gl) {
  Counters& c = *k.cnt;
  c.pair[kPairs].add(true);
  const std::array<int, 2> g = {gr, gl};
  if (opt_.symmetry_filter) {
    const bool ok = symmetry_ok(tcp_asm(k, 0, gr).translation(), tcp_asm(k, 1, gl).translation(),
                                p_.symmetry_margin);
    c.pair[kSymmetry].add(ok, opt_.reasons ? kSymmetryWhy : kPass);
    if (!ok) return false;
  }
  // Hands vs hands: the relative pose of the hands does not depend on the candidate, so it is
  // asked once per grasp pair, in A's frame.
  const std::size_t at = pair_slot(k, g);
  auto& slot = hands_table_[assignment(k)][at];
  std::int8_t v = slot.load();
  if (v < 0) {
    std::array<Eigen::Isometry3d, 2> Ra, Rp;
    for (int a = 0; a < 2; ++a) {
      Ra[a] = rel_.T_world_assembly[k.part[a]] * grasp(k, a, g[a]).T_part_tcp;
      Rp[a] = rel_.T_world_preassembly[k.part[a]] * grasp(k, a, g[a]).T_part_tcp;
    }
    const double wr = grasp(k, 0, gr).width, wl = grasp(k, 1, gl).width;
    // At assembly the hand holding B must also open to let it go (the cycle's release).
    std::array<double, 2> released = {wr, wl};
    for (int a = 0; a < 2; ++a)
      if (k.part[a] == part_index(Part::B)) released[a] += opt_.release_opening;
    const Why why = timed(w.t_hand, [&] {
      const Why at_asm =
          pair_why(col_.hands_hit(Ra[0], released[0], Ra[1], released[1]), kAtAssembly);
      return at_asm != kPass ? at_asm
                             : pair_why(col_.hands_hit(Rp[0], wr, Rp[1], wl), kAtPreassembly);
    });
    hands_why_[assignment(k)][at] = why;
    v = why == kPass ? 1 : 0;
    slot.store(v);
  }
  c.pair[kHandVsHand].add(v > 0, opt_.reasons ? hands_why_[assignment(k)][at] : kPass);
  return v > 0;
}

/// Whether the two parts are apart at {assembly, pre-assembly} (asked once per search).
const std::array<bool, 2>& SearchCore::parts_apart() {
  std::call_once(apart_once_, [&] {
    const Eigen::Isometry3d& A = rel_.T_world_assembly[0];  // identity
    parts_apart_[0] = !col_.parts_collide(A.inverse() * rel_.T_world_assembly[1]);
    parts_apart_[1] =
        !col_.parts_collide(rel_.T_world_preassembly[0].inverse() * rel_.T_world_preassembly[1]);
    apart_why_[0] = parts_apart_[0] ? kPass : static_cast<Why>(kPartsTouchBase + kAtAssembly);
    apart_why_[1] = parts_apart_[1] ? kPass : static_cast<Why>(kPartsTouchBase + kAtPreassembly);
  });
  return parts_apart_;
}

/// Slot of the grasp pair g = {right, left} in the per-assignment pair tables.
std::size_t SearchCore::pair_slot(const Cand& k, const std::array<int, 2>& g) const {
  const int gA = g[k.part[0] == 0 ? 0 : 1], gB = g[k.part[0] == 0 ? 1 : 0];
  return static_cast<std::size_t>(gA) * p_.grasps[1].size() + gB;
}

/// What each arm holds at (pre-)assembly and grasp: its part, jaw at the grasp's width.
std::array<ArmHolding, 2> SearchCore::holding(const Cand& k, int gr, int gl) const {
  const std::array<int, 2> g = {gr, gl};
  std::array<ArmHolding, 2> hold;
  for (int a = 0; a < 2; ++a) {
    hold[a].part = k.part[a];
    hold[a].T_tcp_part = grasp(k, a, g[a]).T_part_tcp.inverse();
    hold[a].width = grasp(k, a, g[a]).width;
  }
  return hold;
}

bool SearchCore::pair_assembly_ok(Worker& w, Cand& k, int gr, int gl) {
  // Pre-assembly first (cheaper: the parts are apart). The two held parts keep their relative
  // pose (T_A_B, or B retreated) in every candidate: it is tested once (parts_apart), and left
  // out of the per-candidate checks.
  const GraspEval& er = k.eval[0][gr];
  const GraspEval& el = k.eval[1][gl];
  const std::array<ArmHolding, 2> hold = holding(k, gr, gl);
  Vector12 qa, qp;
  qa << er.q_asm, el.q_asm;
  qp << er.q_preasm, el.q_preasm;
  const std::array<bool, 2>& apart = parts_apart();
  Why why = !apart[1] ? apart_why_[1] : !apart[0] ? apart_why_[0] : kPass;
  if (why == kPass)
    why = timed(w.t_state, [&]() -> Why {
      if (!col_.state_valid_parts_apart(qp, hold)) return kStateBase + kAtPreassembly;
      if (!col_.state_valid_parts_apart(qa, hold)) return kStateBase + kAtAssembly;
      return kPass;
    });
  k.cnt->pair[kStateAssembly].add(why == kPass, opt_.reasons ? why : kPass);
  return why == kPass;
}

bool SearchCore::pair_table_ok(Worker& w, Cand& k, int gr, int gl) {
  const std::size_t at = pair_slot(k, {gr, gl});
  auto& slot = pair_table_[assignment(k)][at];
  std::int8_t v = slot.load();
  if (v < 0) {
    const TableEntry& tr = table_[0][k.part[0]][gr];
    const TableEntry& tl = table_[1][k.part[1]][gl];
    const std::array<ArmHolding, 2> hold = holding(k, gr, gl);
    Vector12 qg, qpre;
    qg << tr.q_grasp, tl.q_grasp;
    qpre << tr.q_pregrasp, tl.q_pregrasp;
    std::array<ArmHolding, 2> empty;
    empty[0].width = empty[1].width = p_.open_width;
    const Why why = timed(w.t_state, [&]() -> Why {
      if (!col_.state_valid(qg, hold, true)) return kStateBase + kAtGrasp;
      if (!col_.state_valid(qpre, empty, false)) return kStateBase + kAtPregrasp;
      return kPass;
    });
    pair_why_[assignment(k)][at] = why;
    v = why == kPass ? 1 : 0;
    slot.store(v);
  }
  k.cnt->pair[kStateTable].add(v > 0, opt_.reasons ? pair_why_[assignment(k)][at] : kPass);
  return v > 0;
}

// ---------------------------------------------------------------------------------- lines
void SearchCore::mark_stopped(Status why) {
  int none = static_cast<int>(Status::Success);
  reason_.compare_exchange_strong(none, static_cast<int>(why));
  stop_.store(true);
}

int SearchCore::line_why(Worker& w, int arm, const Vector6& q_start,
                         const Eigen::Isometry3d& T_goal, LineSegment segment, Vector6& q_end) {
  // plan_straight_line itself, kinematics only: every state valid, the other arm still.
  static const FunctionValidator kAnyState([](const Vector12&) { return true; });
  StraightLineOptions o;
  o.step = opt_.lines.step;
  o.rotation_step = 0.01;  // rad; unused: the segments here are pure translations
  o.max_joint_step = opt_.lines.max_joint_step;
  o.resolution = kMaxResolution;  // no collision checks between the samples
  o.ik = opt_.ik;
  Vector12 q = p_.q_home;
  q.segment<kArmDof>(arm_offset(Arm(arm))) = q_start;
  std::array<Eigen::Isometry3d, 2> goal = {model_.fk(Arm::Right, q.head<kArmDof>()),
                                           model_.fk(Arm::Left, q.tail<kArmDof>())};
  goal[arm] = T_goal;
  // Only worker 0 may ask the caller's termination; the others its deadline and the flag.
  const Termination stop(term_.remaining(), [this] { return stopping(); });
  const StraightLineResult r = timed(w.t_ik, [&] {
    return plan_straight_line(ik_, kAnyState, q, goal, o, w.main_thread ? term_ : stop);
  });
  if (r.status == Status::Timeout || r.status == Status::Cancelled) {
    mark_stopped(r.status);
    return -1;
  }
  q_end = r.path.back().segment<kArmDof>(arm_offset(Arm(arm)));
  if (r.status == Status::Success) return kPass;
  const int failure = r.failure == StraightLineResult::Failure::JointJump ? kLineJump
                      : r.failure == StraightLineResult::Failure::OffLine ? kLineOff
                                                                          : kLineIk;
  return kLineBase + (segment * 2 + arm) * kLineFailureCount + failure;
}

/// Approach (pre-grasp → grasp) and lift (straight up from the approach's end): the same for
/// every candidate, so once per (arm, part, grasp).
int SearchCore::table_lines(Worker& w, int arm, int part, int g) {
  TableEntry& t = table_[arm][part][g];
  std::lock_guard<std::mutex> lock(t.line_mu);
  if (t.line_state == 1) return kPass;
  if (t.line_state == 0) return t.line_why;
  Vector6 q_grasp, q_lift;
  int why = line_why(w, arm, t.q_pregrasp, tcp_on_table(part, g), kApproach, q_grasp);
  if (why == kPass && opt_.lines.lift_height > 0) {
    Eigen::Isometry3d T = model_.fk(Arm(arm), q_grasp);
    T.translation().z() += opt_.lines.lift_height;
    why = line_why(w, arm, q_grasp, T, kLift, q_lift);
  }
  if (why < 0) return why;  // stopped: left unknown
  t.line_why = static_cast<Why>(why);
  t.line_state = why == kPass ? 1 : 0;
  return why;
}

/// Insert (pre-assembly → assembly; the arm holding A holds still) and retreat (from the
/// insert's end along the TCP's −z), once per (candidate, arm, grasp).
int SearchCore::candidate_lines(Worker& w, Cand& k, int arm, int g) {
  GraspEval& e = k.eval[arm][g];
  if (e.lines >= 0) return e.lines_why;
  Vector6 q_in = e.q_asm, q_out;
  int why = kPass;
  if (k.part[arm] != part_index(Part::A))
    why = line_why(w, arm, e.q_preasm, tcp_asm(k, arm, g), kInsert, q_in);
  const bool retreats = !opt_.lines.retreat_inserting_only || k.part[arm] != part_index(Part::A);
  if (why == kPass && opt_.lines.retreat_distance > 0 && retreats) {
    Eigen::Isometry3d T = model_.fk(Arm(arm), q_in);
    T.translation() -= opt_.lines.retreat_distance * T.linear().col(2);
    why = line_why(w, arm, q_in, T, kRetreat, q_out);
  }
  if (why < 0) return why;
  e.lines_why = static_cast<Why>(why);
  e.lines = 1;
  return why;
}

bool SearchCore::pair_lines_ok(Worker& w, Cand& k, int gr, int gl) {
  if (!opt_.lines.enabled) return true;
  const std::array<int, 2> g = {gr, gl};
  int why = kPass;
  for (int a = 0; a < 2 && why == kPass; ++a) {
    why = table_lines(w, a, k.part[a], g[a]);
    if (why == kPass) why = candidate_lines(w, k, a, g[a]);
  }
  if (why < 0) return false;  // stopped: not counted, the candidate is abandoned
  k.cnt->pair[kStraightLines].add(why == kPass, k.reasons ? static_cast<Why>(why) : kPass);
  return why == kPass;
}

void SearchCore::fill_solution(Worker& w, const Cand& k, int gr, int gl,
                               AssemblySolution& sol) const {
  const TableEntry& tr = table_[0][k.part[0]][gr];
  const TableEntry& tl = table_[1][k.part[1]][gl];
  const GraspEval& er = k.eval[0][gr];
  const GraspEval& el = k.eval[1][gl];
  sol.candidate = k.orientation;
  sol.arm_for_A = k.arm_for_A;
  sol.T_world_A = k.poses.T_world_assembly[0];
  sol.T_world_B = k.poses.T_world_assembly[1];
  sol.part = k.part;
  sol.grasp = {gr, gl};
  sol.q_pregrasp = {tr.q_pregrasp, tl.q_pregrasp};
  sol.q_grasp = {tr.q_grasp, tl.q_grasp};
  sol.q_preassembly = {er.q_preasm, el.q_preasm};
  sol.q_assembly = {er.q_asm, el.q_asm};
  sol.score_terms = terms(w, sol);
  const ScoreWeights& sw = opt_.weights;
  sol.score = sw.grasp * sol.score_terms[0] + sw.joint_margin * sol.score_terms[1] +
              sw.manipulability * sol.score_terms[2] + sw.separation * sol.score_terms[3];
}

// ---------------------------------------------------------------------------------- score
std::array<double, 4> SearchCore::terms(Worker& w, const AssemblySolution& s) const {
  std::array<double, 4> t{};
  t[0] = 0.5 * (p_.grasps[s.part[0]][s.grasp[0]].score + p_.grasps[s.part[1]][s.grasp[1]].score);
  t[0] = std::clamp(t[0], 0.0, 1.0);
  double margin = 1.0, cond = 1.0;
  for (int a = 0; a < 2; ++a) {
    margin = std::min({margin, normalised_joint_margin(model_, Arm(a), s.q_assembly[a]),
                       normalised_joint_margin(model_, Arm(a), s.q_preassembly[a])});
    cond = std::min(cond, inverse_condition(*w.ws[a], s.q_assembly[a]));
  }
  t[1] = margin;
  t[2] = cond;
  const Eigen::Vector3d pr = (s.part[0] == 0 ? s.T_world_A : s.T_world_B) *
                             p_.grasps[s.part[0]][s.grasp[0]].T_part_tcp.translation();
  const Eigen::Vector3d pl = (s.part[1] == 0 ? s.T_world_A : s.T_world_B) *
                             p_.grasps[s.part[1]][s.grasp[1]].T_part_tcp.translation();
  t[3] = std::min(1.0, (pr - pl).norm() / 0.2);
  return t;
}

// ---------------------------------------------------------------------------------- result
// ---------------------------------------------------------------------------------- reasons
namespace {
constexpr int kObstacleKinds = 3;  // the table, the hand's own part, the other part
}

Why SearchCore::contact_why(const HandHit& h, int part, Pose pose) const {
  if (!h.hit()) return kPass;
  const int np = static_cast<int>(labels_.size());
  const int unknown = np - 1;
  if (h.against == HandObstacle::OtherHand) return pair_why(h, pose);
  const int piece = h.piece >= 0 && h.piece < static_cast<int>(piece_label_.size())
                        ? piece_label_[static_cast<std::size_t>(h.piece)]
                        : unknown;
  int obstacle = 0;  // the table
  if (h.against != HandObstacle::Table) {
    const int hit_part = h.against == HandObstacle::PartA ? 0 : 1;
    obstacle = hit_part == part ? 1 : 2;
  }
  return static_cast<Why>(kContactBase + (pose * np + piece) * kObstacleKinds + obstacle);
}

Why SearchCore::pair_why(const HandHit& h, Pose pose) const {
  if (!h.hit()) return kPass;
  const int np = static_cast<int>(labels_.size());
  auto label = [&](int piece) {
    return piece >= 0 && piece < static_cast<int>(piece_label_.size())
               ? piece_label_[static_cast<std::size_t>(piece)]
               : np - 1;
  };
  const int base = kContactBase + kPoseCount * np * kObstacleKinds;
  return static_cast<Why>(base + (pose * np + label(h.piece)) * np + label(h.other_piece));
}

namespace {
/// " touch" after a plural piece label ("fingers"), " touches" after a singular one.
const char* touch(const std::string& label) {
  return !label.empty() && label.back() == 's' ? " touch" : " touches";
}
}  // namespace

std::string SearchCore::reason_name(Why why) const {
  static const char* const kStateAt[kPoseCount] = {
      "robot collides at grasp (parts on the table)", "robot collides at pre-grasp",
      "robot collides at assembly", "robot collides at pre-assembly",
      "robot collides mid-insertion"};
  if (why >= kReachBase && why < kIkBase) {
    const int pose = (why - kReachBase) / 2;
    return std::string((why - kReachBase) % 2 ? "wrist" : "TCP") + " beyond the arm's reach at " +
           kPoseNames[pose];
  }
  if (why >= kIkBase && why < kStateBase)
    return std::string("no IK at ") + kPoseNames[why - kIkBase];
  if (why >= kStateBase && why < kPartsTouchBase) return kStateAt[why - kStateBase];
  if (why >= kPartsTouchBase && why < kSideBase)
    return std::string("parts A and B touch at ") + kPoseNames[why - kPartsTouchBase];
  if (why >= kSideBase && why < kSymmetryWhy)
    return std::string("the ") + to_string(Arm(why - kSideBase)) +
           " arm's part beyond the centre plane";
  if (why == kSymmetryWhy) return "right TCP left of the left TCP";
  if (why >= kLineBase && why < kContactBase) {
    static const char* const kFailure[kLineFailureCount] = {"no IK", "joint jump",
                                                            "TCP off the line"};
    const int c = why - kLineBase;
    const int seg = c / kLineFailureCount / 2, arm = c / kLineFailureCount % 2;
    return std::string(to_string(Arm(arm))) + " arm: " + kFailure[c % kLineFailureCount] +
           " on the " + kLineNames[seg] + " line";
  }
  const int np = static_cast<int>(labels_.size());
  int c = why - kContactBase;
  if (c < kPoseCount * np * kObstacleKinds) {
    const int obstacle = c % kObstacleKinds;
    c /= kObstacleKinds;
    const std::string& piece = labels_[static_cast<std::size_t>(c % np)];
    const char* pose = kPoseNames[c / np];
    if (obstacle == 0) return piece + " below the table top at " + pose;
    return piece + touch(piece) + (obstacle == 1 ? " its own part at " : " the other part at ") +
           pose;
  }
  c -= kPoseCount * np * kObstacleKinds;
  const std::string& left = labels_[static_cast<std::size_t>(c % np)];
  c /= np;
  const std::string& right = labels_[static_cast<std::size_t>(c % np)];
  return "right " + right + touch(right) + " left " + left + " at " + kPoseNames[c / np];
}

std::vector<FunnelStage::Reason> SearchCore::reasons(const Count& c) const {
  std::vector<FunnelStage::Reason> out;
  if (!opt_.reasons) return out;
  for (const auto& [why, n] : c.why) out.emplace_back(reason_name(why), n);
  // Names can repeat only if two codes print the same; merge, then order deterministically.
  std::sort(out.begin(), out.end());
  std::vector<FunnelStage::Reason> merged;
  for (auto& r : out) {
    if (!merged.empty() && merged.back().first == r.first)
      merged.back().second += r.second;
    else
      merged.push_back(std::move(r));
  }
  std::stable_sort(merged.begin(), merged.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  return merged;
}

void SearchCore::push_arm_stages(const Counters& sum, const ArmStage* first, const ArmStage* last,
                                 std::vector<FunnelStage>& out) const {
  for (int a = 0; a < 2; ++a)
    for (const ArmStage* st = first; st != last; ++st) {
      const Count& c = sum.arm[a][*st];
      out.push_back({kArmStageNames[*st], to_string(Arm(a)), c.tested, c.passed, reasons(c)});
    }
}

void SearchCore::push_pair_stages(const Counters& sum, int from, int to,
                                  std::vector<FunnelStage>& out) const {
  for (int s = from; s < to; ++s) {
    if (s == kSymmetry && !opt_.symmetry_filter) continue;
    if (s == kStraightLines && !opt_.lines.enabled) continue;
    const Count& c = sum.pair[s];
    out.push_back({kPairStageNames[s], "both", c.tested, c.passed, reasons(c)});
  }
}

SearchResult SearchCore::collect(const std::vector<Worker>& w) {
  SearchResult r;
  r.method = opt_.method;
  const int last = std::min(total_ - 1, limit_.load());
  // Candidates the answer depends on: 0..last, those completed (all of them unless stopped).
  Counters sum;
  std::vector<AssemblySolution> sols;
  int examined = 0;
  const int na = static_cast<int>(p_.arm_for_A.size());
  for (int c = 0; c <= last; ++c) {
    if (!done_[c]) continue;
    ++examined;
    sum += counters_[c];
    for (auto& s : solutions_[c]) sols.push_back(std::move(s));
    r.pairs_per_candidate.push_back(
        {order_[c / na], p_.arm_for_A[c % na], static_cast<int>(counters_[c].solutions)});
  }
  r.candidates_examined = examined;
  if (strategy_.first_solution_only() && sols.size() > 1) sols.resize(1);
  std::stable_sort(
      sols.begin(), sols.end(),
      [](const AssemblySolution& a, const AssemblySolution& b) { return a.score > b.score; });
  if (opt_.max_solutions > 0 && static_cast<int>(sols.size()) > opt_.max_solutions)
    sols.resize(opt_.max_solutions);
  r.solutions = std::move(sols);

  r.funnel.push_back({"candidates", "both", examined, examined, {}});
  if (opt_.side_constraint)
    r.funnel.push_back({"side", "both", sum.side.tested, sum.side.passed, reasons(sum.side)});
  strategy_.funnel(*this, sum, r.funnel);
  r.funnel.push_back({"solutions", "both", sum.solutions, sum.solutions, {}});

  for (const auto& wk : w) {
    r.time_hand += wk.t_hand;
    r.time_ik += wk.t_ik;
    r.time_state += wk.t_state;
    r.ik_calls += wk.ik_calls;
  }
  r.wall_time = std::chrono::duration<double>(Clock::now() - start_).count();
  if (stop_.load())
    r.status = static_cast<Status>(reason_.load());
  else
    r.status = r.solutions.empty() ? Status::Infeasible : Status::Success;
  return r;
}

}  // namespace dualasm::search_detail
