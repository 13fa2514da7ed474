#include "dualasm/io/srdf.h"

#include <tinyxml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <locale>
#include <map>
#include <set>
#include <sstream>

#include "dualasm/core/errors.h"
#include "dualasm/core/xml_depth.h"

namespace dualasm {
namespace {

/// A joint of the URDF: its index in q12 (-1 when held) and whether it can move at all.
struct JointSlot {
  int q_index = -1;
  bool movable = false;
};

std::string in_quotes(const std::string& s) { return "\"" + s + "\""; }

/// Checks and reads one SRDF document against its robot; messages start with `source:`.
class SrdfReader {
 public:
  SrdfReader(const RobotModel& model, std::string source)
      : model_(model), source_(std::move(source)) {
    for (const LinkInfo& l : model_.links())
      if (!l.joint_name.empty())
        joints_[l.joint_name] = {l.q_index, l.joint_type != JointType::Fixed};
  }

  Srdf read(const std::string& xml) {
    // TinyXML recurses once per nested element: measured first, without recursion.
    const std::size_t depth = xml_max_depth(xml);
    if (depth > kMaxXmlDepth)
      fail("XML elements nested " + std::to_string(depth) + " deep, more than the " +
           std::to_string(kMaxXmlDepth) + " accepted");
    TiXmlDocument doc;
    doc.Parse(xml.c_str(), nullptr, TIXML_ENCODING_UTF8);
    if (doc.Error())
      fail("not a valid SRDF: malformed XML at line " + std::to_string(doc.ErrorRow()) +
           ", column " + std::to_string(doc.ErrorCol()) + ": " + doc.ErrorDesc());
    const TiXmlElement* robot = doc.RootElement();
    if (!robot) fail("not a valid SRDF: no root element");
    if (std::string(robot->Value()) != "robot")
      fail("not a valid SRDF: the root element is <" + std::string(robot->Value()) +
           ">, expected <robot>");

    Srdf srdf;
    srdf.source = source_;
    srdf.robot_name = attribute(*robot, "name");
    int pair_count = 0, state_count = 0;
    for (const TiXmlElement* e = robot->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string tag = e->Value();
      if (tag == "disable_collisions")
        srdf.disabled_collisions.push_back(disabled_pair(*e, pair_count++));
      else if (tag == "group_state")
        srdf.group_states.push_back(group_state(*e, state_count++, srdf));
    }
    return srdf;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw SrdfError(source_ + ": " + what); }

  static std::string attribute(const TiXmlElement& e, const char* name) {
    const char* value = e.Attribute(name);
    return value ? value : "";
  }

  /// "<disable_collisions> #3 (line 12)": which element a message is about.
  static std::string element(const TiXmlElement& e, int index) {
    return "<" + std::string(e.Value()) + "> #" + std::to_string(index) + " (line " +
           std::to_string(e.Row()) + ")";
  }

  DisabledCollision disabled_pair(const TiXmlElement& e, int index) const {
    DisabledCollision pair{attribute(e, "link1"), attribute(e, "link2"), attribute(e, "reason")};
    if (pair.link1.empty() || pair.link2.empty())
      fail(element(e, index) + " needs link1 and link2");
    for (const auto& [attr, link] : {std::pair{"link1", &pair.link1}, {"link2", &pair.link2}}) {
      try {
        model_.link_index(*link);
      } catch (const InputError& err) {
        fail(element(e, index) + " " + attr + ": " + err.what());  // lists the URDF's links
      }
    }
    return pair;
  }

  GroupState group_state(const TiXmlElement& e, int index, const Srdf& so_far) const {
    GroupState state{attribute(e, "name"), attribute(e, "group"), {}};
    const std::string where = element(e, index);
    if (state.name.empty() || state.group.empty()) fail(where + " needs name and group");
    if (so_far.group_state(state.name))
      fail(where + ": a second group state named " + in_quotes(state.name));
    std::set<std::string> seen;
    for (const TiXmlElement* j = e.FirstChildElement("joint"); j;
         j = j->NextSiblingElement("joint")) {
      const std::string name = attribute(*j, "name");
      const std::string at =
          "group state " + in_quotes(state.name) + " (line " + std::to_string(j->Row()) + ")";
      if (name.empty()) fail(at + ": a <joint> needs a name");
      const auto slot = joints_.find(name);
      if (slot == joints_.end()) fail(at + ": the URDF has no joint " + in_quotes(name));
      if (!slot->second.movable) fail(at + ": joint " + in_quotes(name) + " is fixed in the URDF");
      if (!seen.insert(name).second) fail(at + ": joint " + in_quotes(name) + " is given twice");
      state.joints.emplace_back(name, value(*j, at + ": joint " + in_quotes(name)));
    }
    return state;
  }

  /// The `value` attribute as one finite number (rad or m), read in the C locale.
  double value(const TiXmlElement& joint, const std::string& what) const {
    const char* text = joint.Attribute("value");
    if (!text) fail(what + " has no value");
    std::istringstream in(text);
    in.imbue(std::locale::classic());
    double v = 0.0;
    in >> v;
    const bool whole = in && (in >> std::ws).eof();
    if (!whole || !std::isfinite(v))
      fail(what + ": value must be one finite number (rad or m), got " + in_quotes(text));
    return v;
  }

  const RobotModel& model_;
  std::string source_;
  std::map<std::string, JointSlot> joints_;
};

}  // namespace

const GroupState* Srdf::group_state(const std::string& name) const {
  for (const GroupState& s : group_states)
    if (s.name == name) return &s;
  return nullptr;
}

Srdf read_srdf_string(const std::string& xml, const RobotModel& model, const std::string& source) {
  return SrdfReader(model, source).read(xml);
}

Srdf read_srdf_file(const std::string& path, const RobotModel& model) {
  if (path.find('\0') != std::string::npos)
    throw SrdfError("SRDF file " + in_quotes(path) + ": the path contains a NUL byte");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw SrdfError("SRDF file " + in_quotes(path) + " does not exist");
  if (!std::filesystem::is_regular_file(path, ec))
    throw SrdfError("SRDF file " + in_quotes(path) + " is not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SrdfError("SRDF file " + in_quotes(path) + " cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  if (!in) throw SrdfError("SRDF file " + in_quotes(path) + " cannot be read");
  return read_srdf_string(text.str(), model, path);
}

Vector12 group_state_q12(const GroupState& state, const RobotModel& model,
                         const std::string& source) {
  const std::string where = source + ": group state " + in_quotes(state.name);
  std::map<std::string, double> values(state.joints.begin(), state.joints.end());
  Vector12 q;
  for (Arm arm : {Arm::Right, Arm::Left}) {
    const auto& names = model.joint_names(arm);
    for (int i = 0; i < kArmDof; ++i) {
      const auto it = values.find(names[i]);
      if (it == values.end())
        throw SrdfError(where + " gives no value for arm joint " + in_quotes(names[i]) +
                        " (a pose needs all 12: " + model.joint_names(Arm::Right).front() + ".." +
                        model.joint_names(Arm::Right).back() + ", " +
                        model.joint_names(Arm::Left).front() + ".." +
                        model.joint_names(Arm::Left).back() + ")");
      const double lo = model.lower_limits(arm)[i], hi = model.upper_limits(arm)[i];
      if (it->second < lo || it->second > hi) {
        std::ostringstream msg;
        msg << where << ": " << names[i] << " = " << it->second << " is outside the URDF limits ["
            << lo << ", " << hi << "]";
        throw SrdfError(msg.str());
      }
      q[arm_offset(arm) + i] = it->second;
    }
  }
  return q;
}

Vector12 initial_pose(const RobotModel& model, const Srdf* srdf) {
  if (srdf)
    if (const GroupState* state = srdf->group_state(kInitialGroupState))
      return group_state_q12(*state, model, srdf->source);
  return Vector12::Zero();
}

}  // namespace dualasm
