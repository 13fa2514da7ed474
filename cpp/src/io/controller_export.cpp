#include "dualasm/io/controller_export.h"

#include <stdlib.h>  // mkdtemp

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "dualasm/core/errors.h"
#include "dualasm/core/types.h"

namespace dualasm {

namespace {

constexpr const char* kArmNames[2] = {"right", "left"};

std::string shape(Eigen::Index rows, Eigen::Index cols) {
  return "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
}

void require_all_finite(const Eigen::MatrixXd& M, const std::string& what) {
  if (!M.allFinite()) throw InputError(what + " has non-finite entries (NaN or inf)");
}

void check_inputs(const Eigen::VectorXd& times, const Eigen::MatrixXd& q,
                  const std::vector<std::pair<int, int>>& segments, const Eigen::MatrixXd& widths,
                  const std::vector<std::string>& names) {
  const Eigen::Index T = times.size();
  if (T < 1) throw InputError("times is empty: a trajectory needs at least one sample");
  if (q.rows() != T || q.cols() != kDualDof)
    throw InputError("q has shape " + shape(q.rows(), q.cols()) + ", expected " +
                     shape(T, kDualDof) + ": one row [right 6, left 6] rad per time");
  if (widths.rows() != T || widths.cols() != 2)
    throw InputError("gripper_widths has shape " + shape(widths.rows(), widths.cols()) +
                     ", expected " + shape(T, 2) + ": one row [right, left] m per time");
  if (names.size() != static_cast<size_t>(kDualDof))
    throw InputError("joint_names has " + std::to_string(names.size()) +
                     " names, expected 12 in q's order (RARM_JOINT0..5, LARM_JOINT0..5)");
  for (const auto& n : names)
    if (n.empty()) throw InputError("joint_names has an empty name");
  require_all_finite(times, "times");
  require_all_finite(q, "q");
  require_all_finite(widths, "gripper_widths");
  for (Eigen::Index i = 1; i < T; ++i)
    if (times[i] < times[i - 1])
      throw InputError("times decrease at sample " + std::to_string(i) + " (" +
                       std::to_string(times[i - 1]) + " s, then " + std::to_string(times[i]) +
                       " s): expected non-decreasing times");
  for (const auto& [a, b] : segments)
    if (a < 0 || b < a || b >= T)
      throw InputError("segments has span [" + std::to_string(a) + ", " + std::to_string(b) +
                       "], expected 0 ≤ start ≤ end < " + std::to_string(T) + " (sample indices)");
}

/// (T, 12) rad/s: central differences within each span, then 0 at every span's ends (in that
/// order, so a sample shared by two spans is at rest).
Eigen::MatrixXd velocities(const Eigen::VectorXd& t, const Eigen::MatrixXd& q,
                           const std::vector<std::pair<int, int>>& spans) {
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(q.rows(), q.cols());
  for (const auto& [a, b] : spans)
    for (int i = a + 1; i < b; ++i) {
      const double dt = t[i + 1] - t[i - 1];
      if (!(dt > 0))
        throw InputError("times: samples " + std::to_string(i - 1) + " and " +
                         std::to_string(i + 1) +
                         " inside one segment have the same time; expected increasing times");
      for (Eigen::Index c = 0; c < q.cols(); ++c) v(i, c) = (q(i + 1, c) - q(i - 1, c)) / dt;
    }
  for (const auto& [a, b] : spans) v.row(a).setZero(), v.row(b).setZero();
  return v;
}

JointTrajectory arm_trajectory(const Eigen::VectorXd& t, const Eigen::MatrixXd& q,
                               const Eigen::MatrixXd& v, const std::vector<std::string>& names,
                               int first, int count) {
  JointTrajectory traj;
  traj.joint_names.assign(names.begin() + first, names.begin() + first + count);
  traj.points.resize(t.size());
  for (Eigen::Index i = 0; i < t.size(); ++i) {
    auto& p = traj.points[i];
    p.positions.resize(count);
    p.velocities.resize(count);
    for (int c = 0; c < count; ++c)
      p.positions[c] = q(i, first + c), p.velocities[c] = v(i, first + c);
    p.time_from_start = t[i] - t[0];
  }
  return traj;
}

bool jaw_moves(const Eigen::MatrixXd& w, Eigen::Index i, int k) {
  return std::abs(w(i + 1, k) - w(i, k)) > kJawMotionTol;
}

/// One event at t = 0 (the starting width), then one where each run of jaw motion starts, to the
/// width at the run's end.
std::vector<GripperEvent> gripper_events(const Eigen::VectorXd& t, const Eigen::MatrixXd& w,
                                         int k) {
  std::vector<GripperEvent> out{{0.0, w(0, k), kGripperEffort}};
  const Eigen::Index last = t.size() - 1;
  for (Eigen::Index i = 0; i < last;) {
    if (!jaw_moves(w, i, k)) {
      ++i;
      continue;
    }
    Eigen::Index j = i + 1;
    while (j < last && jaw_moves(w, j, k)) ++j;
    out.push_back({t[i] - t[0], w(j, k), kGripperEffort});
    i = j;
  }
  return out;
}

// --- YAML ------------------------------------------------------------------------------------

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '\\' || c == '"') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string flow_list(const std::vector<double>& xs) {
  std::string out = "[";
  for (size_t i = 0; i < xs.size(); ++i) out += (i ? ", " : "") + yaml_double(xs[i]);
  return out + "]";
}

std::string flow_list(const std::vector<std::string>& xs) {
  std::string out = "[";
  for (size_t i = 0; i < xs.size(); ++i) out += (i ? ", " : "") + quoted(xs[i]);
  return out + "]";
}

/// A Duration block: `key:` at `pad`, sec / nanosec two deeper.
void duration_block(std::ostringstream& os, const std::string& first, const std::string& pad,
                    double seconds) {
  const RosDuration d = ros_duration(seconds);
  os << first << "time_from_start:\n"
     << pad << "  sec: " << d.sec << "\n"
     << pad << "  nanosec: " << d.nanosec << "\n";
}

std::string trajectory_yaml(const JointTrajectory& traj) {
  std::ostringstream os;
  os << "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: \"\"\n";
  os << "joint_names: " << flow_list(traj.joint_names) << "\n";
  if (traj.points.empty()) return os.str() + "points: []\n";
  os << "points:\n";
  for (const auto& p : traj.points) {
    os << "  - positions: " << flow_list(p.positions) << "\n"
       << "    velocities: " << flow_list(p.velocities) << "\n"
       << "    accelerations: []\n    effort: []\n";
    duration_block(os, "    ", "    ", p.time_from_start);
  }
  return os.str();
}

std::string grippers_yaml(const std::array<std::vector<GripperEvent>, 2>& grippers) {
  std::ostringstream os;
  os << "events:\n";
  for (int k = 0; k < 2; ++k) {
    os << "  " << kArmNames[k] << "_gripper:";
    if (grippers[k].empty()) {
      os << " []\n";
      continue;
    }
    os << "\n";
    for (const auto& e : grippers[k]) {
      duration_block(os, "    - ", "      ", e.time_from_start);
      os << "      command:\n"
         << "        position: " << yaml_double(e.position) << "\n"
         << "        max_effort: " << yaml_double(e.max_effort) << "\n";
    }
  }
  return os.str();
}

/// Removes a temporary folder on every way out.
struct TempDir {
  std::filesystem::path path;
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

}  // namespace

ControllerExport build_controller_export(const Eigen::VectorXd& times, const Eigen::MatrixXd& q,
                                         const std::vector<std::pair<int, int>>& segments,
                                         const Eigen::MatrixXd& gripper_widths,
                                         const std::vector<std::string>& joint_names) {
  check_inputs(times, q, segments, gripper_widths, joint_names);
  const int T = static_cast<int>(times.size());
  const auto spans = segments.empty() ? std::vector<std::pair<int, int>>{{0, T - 1}} : segments;
  const Eigen::MatrixXd v = velocities(times, q, spans);
  ControllerExport e;
  e.right_arm = arm_trajectory(times, q, v, joint_names, 0, kArmDof);
  e.left_arm = arm_trajectory(times, q, v, joint_names, kArmDof, kArmDof);
  e.both_arms = arm_trajectory(times, q, v, joint_names, 0, kDualDof);
  for (int k = 0; k < 2; ++k) e.grippers[k] = gripper_events(times, gripper_widths, k);
  return e;
}

RosDuration ros_duration(double seconds) {
  const double ns = std::nearbyint(seconds * 1e9);  // default rounding: ties to even
  if (!std::isfinite(ns) || std::abs(ns) > 9e18)
    throw InputError("time_from_start " + std::to_string(seconds) + " s is not a finite duration");
  const auto n = static_cast<std::int64_t>(ns);
  constexpr std::int64_t kGiga = 1'000'000'000;
  std::int64_t sec = n / kGiga, rem = n % kGiga;
  if (rem < 0) rem += kGiga, sec -= 1;  // floor, so nanosec stays in [0, 1e9)
  return {sec, rem};
}

std::string yaml_double(double x) {
  if (!std::isfinite(x))
    throw InputError("cannot export a non-finite number (" + std::to_string(x) + ")");
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::scientific);
  const std::string sci(buf, r.ptr);  // shortest round trip: "-d.ddde±XX"
  const size_t epos = sci.find('e');
  const bool neg = sci[0] == '-';
  std::string digits;
  for (size_t i = neg; i < epos; ++i)
    if (sci[i] != '.') digits += sci[i];
  const int exp = std::stoi(sci.substr(epos + 1));
  std::string out = neg ? "-" : "";
  if (exp < -4 || exp >= 16) {  // Python repr's switch to exponent notation
    out += digits.substr(0, 1) + "." + (digits.size() > 1 ? digits.substr(1) : "0");
    const int a = std::abs(exp);
    return out + (exp < 0 ? "e-" : "e+") + (a < 10 ? "0" : "") + std::to_string(a);
  }
  if (exp < 0) return out + "0." + std::string(-exp - 1, '0') + digits;
  const size_t whole = static_cast<size_t>(exp) + 1;
  if (digits.size() <= whole) return out + digits + std::string(whole - digits.size(), '0') + ".0";
  return out + digits.substr(0, whole) + "." + digits.substr(whole);
}

std::vector<std::pair<std::string, std::string>> ros_export_files(const ControllerExport& e) {
  return {{"right_arm.yaml", trajectory_yaml(e.right_arm)},
          {"left_arm.yaml", trajectory_yaml(e.left_arm)},
          {"both_arms.yaml", trajectory_yaml(e.both_arms)},
          {"grippers.yaml", grippers_yaml(e.grippers)}};
}

std::vector<std::pair<std::string, std::filesystem::path>> write_ros_export(
    const ControllerExport& e, const std::filesystem::path& folder) {
  namespace fs = std::filesystem;
  const auto files = ros_export_files(e);  // before touching the disk: bad values throw here
  if (fs::exists(folder) && !fs::is_directory(folder))
    throw InputError("export folder " + folder.string() + " exists and is not a folder");
  fs::create_directories(folder);
  std::string pattern = (folder / ".export-XXXXXX").string();
  if (!mkdtemp(pattern.data()))
    throw std::runtime_error("cannot create a temporary folder in " + folder.string());
  TempDir tmp{pattern};
  for (const auto& [name, text] : files) {
    std::ofstream f(tmp.path / name, std::ios::binary);
    f << text;
    f.close();
    if (!f) throw std::runtime_error("cannot write " + (tmp.path / name).string());
  }
  std::vector<std::pair<std::string, fs::path>> out;
  for (const auto& [name, text] : files) {
    fs::rename(tmp.path / name, folder / name);
    out.emplace_back(name, folder / name);
  }
  return out;
}

}  // namespace dualasm
