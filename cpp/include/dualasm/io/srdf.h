#pragma once
// The robot's semantic description (SRDF, as MoveIt writes it): link pairs never checked against
// each other and named joint configurations. Read against the RobotModel it describes, so that a
// link or joint the robot lacks is an error here and not a surprise in the collision scene.
//
//   <robot name="...">
//     <disable_collisions link1="A" link2="B" reason="Always"/>
//     <group_state name="initial" group="arms"> <joint name="RARM_JOINT0" value="-0.01"/> ...
//   </robot>
// Other elements (<group>, <end_effector>, ...) are accepted and not read.
#include <string>
#include <utility>
#include <vector>

#include "dualasm/core/types.h"
#include "dualasm/kinematics/robot_model.h"

namespace dualasm {

/// The group state a robot starts from (and returns to) when no other home is given.
inline constexpr const char* kInitialGroupState = "initial";

/// A link pair the collision scene skips (e.g. primitives that overlap in every configuration).
struct DisabledCollision {
  std::string link1, link2;
  std::string reason;  ///< as written ("Always", "Adjacent", ...; may be empty)
};

/// A named joint configuration: joint name → value (rad or m), in file order.
struct GroupState {
  std::string name;
  std::string group;
  std::vector<std::pair<std::string, double>> joints;
};

/// An SRDF checked against its robot: every link and joint it names exists in the URDF.
struct Srdf {
  std::string robot_name;  ///< the <robot name=...> attribute
  std::string source;      ///< the file read, or the `source` given with the text
  std::vector<DisabledCollision> disabled_collisions;
  std::vector<GroupState> group_states;

  /// The group state called `name`, or nullptr.
  const GroupState* group_state(const std::string& name) const;
};

/// Reads an SRDF file for `model`. Throws SrdfError (a UrdfError) naming the file and element on
/// a missing file, malformed XML, nesting deeper than kMaxXmlDepth, a root other than <robot>, a
/// <disable_collisions> without link1/link2 or naming a link `model` lacks, a <group_state>
/// without name/group, a repeated group state name, or a <joint> without a name, naming a joint
/// `model` lacks (or a fixed one), or whose value is not one finite number.
Srdf read_srdf_file(const std::string& path, const RobotModel& model);
/// The same for SRDF text; `source` names it in error messages.
Srdf read_srdf_string(const std::string& xml, const RobotModel& model,
                      const std::string& source = "<string>");

/// q12 = [right 6, left 6] (rad) of a group state: its values of the 12 arm joints. Throws
/// SrdfError naming the state when it leaves an arm joint out or puts one outside the URDF's
/// limits. Values of other joints (chest, head: held by the model) are not part of q12.
Vector12 group_state_q12(const GroupState& state, const RobotModel& model,
                         const std::string& source = "<srdf>");

/// The robot's initial pose q12 (rad): the SRDF's group state "initial" (kInitialGroupState)
/// when `srdf` has one, else the URDF's zero configuration (every arm joint at 0).
Vector12 initial_pose(const RobotModel& model, const Srdf* srdf = nullptr);

}  // namespace dualasm
