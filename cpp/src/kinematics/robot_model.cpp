#include "dualasm/kinematics/robot_model.h"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <locale>
#include <map>
#include <mutex>
#include <set>
#include <sstream>

#include "dualasm/core/errors.h"
#include "dualasm/core/xml_depth.h"
#include "kdl_convert.h"

namespace fs = std::filesystem;

namespace dualasm {
namespace {

using detail::to_eigen;
using detail::to_kdl;

Eigen::Isometry3d to_eigen(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

Eigen::Isometry3d joint_motion(JointType type, const Eigen::Vector3d& axis, double q) {
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  if (type == JointType::Revolute) M.linear() = Eigen::AngleAxisd(q, axis).toRotationMatrix();
  if (type == JointType::Prismatic) M.translation() = axis * q;
  return M;
}

/// Collects urdfdom's console messages so a parse failure can say why.
class CaptureErrors : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages += "  " + text + "\n";
  }
  std::string messages;
};

/// Parses the URDF with urdfdom; `console` receives what urdfdom reported (warnings and errors).
urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& xml, const std::string& source,
                                         std::string& console) {
  static std::mutex mutex;  // console_bridge's handler is process-global
  std::lock_guard<std::mutex> lock(mutex);
  CaptureErrors capture;
  console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
  const console_bridge::LogLevel previous_level = console_bridge::getLogLevel();
  // urdfdom puts text from the file into printf format strings ("Unable to parse component
  // [" + value + "]..."): a '%' in the file is then a conversion that reads garbage (a crash
  // found by fuzzing). console_bridge formats only for a handler at a level it logs, so such a
  // file is parsed with logging off, and its messages are lost.
  const bool unsafe = xml.find('%') != std::string::npos;
  if (unsafe) {
    console_bridge::noOutputHandler();
    console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  } else {
    console_bridge::useOutputHandler(&capture);
  }
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    capture.messages += std::string("  ") + e.what() + "\n";
  }
  console_bridge::setLogLevel(previous_level);
  console_bridge::useOutputHandler(previous);
  if (unsafe && !model)
    capture.messages += "  (urdfdom's own messages are not shown for a file holding '%')\n";
  console = capture.messages;
  if (!model) {
    throw UrdfError(source + ": not a valid URDF" +
                    (capture.messages.empty() ? std::string(".") : ":\n" + capture.messages));
  }
  return model;
}

// ---- <collision> and <visual> elements, checked in the raw XML -------------------------------
// urdfdom 3 stops reading a link's <collision> elements at the first one it cannot parse (a NaN
// or inf number, an empty <geometry>, an unknown shape), keeps the earlier ones and only logs to
// the console; it accepts negative sizes. So every <collision> (and <visual>, read the same way)
// is checked here, in the XML, and the converter then requires urdfdom to have kept all of them.

/// Whitespace-separated numbers, each read as urdfdom reads one (classic locale, whole token).
bool read_numbers(const char* text, std::vector<double>& out) {
  out.clear();
  std::istringstream words{std::string(text)};
  std::string word;
  while (words >> word) {
    std::istringstream in(word);
    in.imbue(std::locale::classic());
    double v;
    in >> v;
    if (in.fail() || !in.eof() || !std::isfinite(v)) return false;
    out.push_back(v);
  }
  return true;
}

/// Checks one <collision> or <visual> element (`kind`) of a link in the XML.
class GeometryXmlChecker {
 public:
  GeometryXmlChecker(const std::string& source, const std::string& link, const std::string& kind,
                     int index, int count, const TiXmlElement& element)
      : col_(element) {
    std::ostringstream w;
    w << source << ": link \"" << link << "\" <" << kind << "> " << index + 1 << " of " << count;
    if (const char* name = element.Attribute("name"))
      w << " (\"" << name << "\")";
    else
      w << " (unnamed)";
    where_ = w.str();
  }

  void check() const {
    if (const TiXmlElement* origin = col_.FirstChildElement("origin")) {
      vector3(*origin, "origin", "xyz", false, false);
      vector3(*origin, "origin", "rpy", false, false);
    }
    const TiXmlElement* geometry = col_.FirstChildElement("geometry");
    if (!geometry) fail("no <geometry> element");
    const TiXmlElement* shape = geometry->FirstChildElement();
    if (!shape) fail("empty <geometry> (expected one <box>, <cylinder>, <sphere> or <mesh>)");
    const std::string kind = shape->ValueStr();
    if (kind == "box") {
      vector3(*shape, "box", "size", true, true);
    } else if (kind == "cylinder") {
      scalar(*shape, "cylinder", "radius");
      scalar(*shape, "cylinder", "length");
    } else if (kind == "sphere") {
      scalar(*shape, "sphere", "radius");
    } else if (kind == "mesh") {
      const char* file = shape->Attribute("filename");
      if (!file || !*file) fail("<mesh> has no filename");
      if (shape->Attribute("scale")) {
        const auto v = vector3(*shape, "mesh", "scale", false, false);
        if (v[0] == 0 || v[1] == 0 || v[2] == 0)
          fail(attribute("mesh", "scale", shape->Attribute("scale")) +
               " has a zero component (the mesh would be flat)");
      }
    } else {
      fail("unsupported geometry <" + kind + "> (box, cylinder, sphere and mesh are supported)");
    }
  }

  /// The <color rgba> of `material` (a <material> element) checked: 4 finite numbers in
  /// [0, 1]. False when it has no <color>.
  bool color(const TiXmlElement& material, Eigen::Vector4d& rgba) const {
    const TiXmlElement* c = material.FirstChildElement("color");
    if (!c) return false;
    const char* text = c->Attribute("rgba");
    if (!text) fail("<material> <color> has no rgba attribute");
    std::vector<double> v;
    if (!read_numbers(text, v) || v.size() != 4)
      fail("<material> " + attribute("color", "rgba", text) + " is not 4 finite numbers");
    for (double x : v)
      if (x < 0 || x > 1)
        fail("<material> " + attribute("color", "rgba", text) +
             " has a component outside [0, 1] (red, green, blue, alpha)");
    rgba = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
    return true;
  }

  [[noreturn]] void fail(const std::string& why) const { throw UrdfError(where_ + ": " + why); }

 private:
  static std::string attribute(const std::string& element, const std::string& name,
                               const char* value) {
    return "<" + element + " " + name + "=\"" + value + "\">";
  }

  std::vector<double> vector3(const TiXmlElement& e, const std::string& element,
                              const std::string& name, bool required, bool non_negative) const {
    const char* text = e.Attribute(name.c_str());
    if (!text) {
      if (required) fail("<" + element + "> has no " + name + " attribute");
      return {0, 0, 0};
    }
    std::vector<double> v;
    if (!read_numbers(text, v) || v.size() != 3)
      fail(attribute(element, name, text) + " is not 3 finite numbers");
    if (non_negative && (v[0] < 0 || v[1] < 0 || v[2] < 0))
      fail(attribute(element, name, text) + " has a negative component");
    return v;
  }

  void scalar(const TiXmlElement& e, const std::string& element, const std::string& name) const {
    const char* text = e.Attribute(name.c_str());
    if (!text) fail("<" + element + "> has no " + name + " attribute");
    std::vector<double> v;
    if (!read_numbers(text, v) || v.size() != 1)
      fail(attribute(element, name, text) + " is not a finite number");
    if (v[0] < 0) fail(attribute(element, name, text) + " is negative");
  }

  const TiXmlElement& col_;
  std::string where_;
};

/// What the XML says of one <visual>'s material (urdfdom keeps no "has a colour" flag).
struct VisualMaterial {
  std::string name;
  bool has_color = false;
  Eigen::Vector4d rgba = Eigen::Vector4d(0, 0, 0, 1);
};

/// Per link, as read from the raw XML.
struct LinkXml {
  int collisions = 0;                   ///< number of <collision> elements
  std::vector<VisualMaterial> visuals;  ///< one per <visual> element, in file order
};

/// Robot-level <material name><color rgba/></material>s: name -> rgba (checked).
std::map<std::string, Eigen::Vector4d> robot_materials(const TiXmlElement& robot,
                                                       const std::string& source) {
  std::map<std::string, Eigen::Vector4d> out;
  for (const TiXmlElement* m = robot.FirstChildElement("material"); m;
       m = m->NextSiblingElement("material")) {
    const char* name = m->Attribute("name");
    if (!name) continue;  // urdfdom rejects a nameless material itself
    const std::string where = source + ": <material name=\"" + name + "\">";
    const TiXmlElement* c = m->FirstChildElement("color");
    if (!c) continue;
    const char* text = c->Attribute("rgba");
    std::vector<double> v;
    if (!text || !read_numbers(text, v) || v.size() != 4)
      throw UrdfError(where + " <color rgba=\"" + (text ? text : "") +
                      "\">: expected 4 finite numbers");
    for (double x : v)
      if (x < 0 || x > 1)
        throw UrdfError(where + " <color rgba=\"" + text +
                        "\"> has a component outside [0, 1] (red, green, blue, alpha)");
    out[name] = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
  }
  return out;
}

/// Checks every <collision> and <visual> of every link and reads the visuals' colours.
std::map<std::string, LinkXml> check_link_xml(const std::string& xml, const std::string& source) {
  std::map<std::string, LinkXml> out;
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  const TiXmlElement* robot = doc.Error() ? nullptr : doc.FirstChildElement("robot");
  if (!robot) return out;  // urdfdom has accepted it, so this does not happen
  const auto materials = robot_materials(*robot, source);
  for (const TiXmlElement* link = robot->FirstChildElement("link"); link;
       link = link->NextSiblingElement("link")) {
    const char* name = link->Attribute("name");
    if (!name) continue;
    LinkXml& info = out[name];
    for (const char* kind : {"collision", "visual"}) {
      std::vector<const TiXmlElement*> elements;
      for (const TiXmlElement* c = link->FirstChildElement(kind); c;
           c = c->NextSiblingElement(kind))
        elements.push_back(c);
      const int n = static_cast<int>(elements.size());
      for (int i = 0; i < n; ++i) {
        const GeometryXmlChecker checker(source, name, kind, i, n, *elements[i]);
        checker.check();
        if (std::string(kind) == "collision") continue;
        VisualMaterial vm;
        if (const TiXmlElement* m = elements[i]->FirstChildElement("material")) {
          const char* mname = m->Attribute("name");
          // urdfdom then drops the link's <visual> and <collision> elements alike
          if (!mname) checker.fail("<material> has no name attribute");
          vm.name = mname;
          vm.has_color = checker.color(*m, vm.rgba);
          if (!vm.has_color && materials.count(vm.name)) {
            vm.has_color = true;
            vm.rgba = materials.at(vm.name);
          }
        }
        info.visuals.push_back(vm);
      }
      if (std::string(kind) == "collision") info.collisions = n;
    }
  }
  return out;
}

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

/// Whether dir/package.xml declares <name>pkg</name> (a package folder under another name).
bool package_xml_names(const fs::path& dir, const std::string& pkg) {
  std::ifstream in(dir / "package.xml");
  if (!in) return false;
  std::stringstream text;
  text << in.rdbuf();
  return text.str().find("<name>" + pkg + "</name>") != std::string::npos;
}

std::string resolve_mesh(const std::string& uri, const RobotModelOptions& options,
                         const std::string& base_dir, const std::string& where) {
  const std::string pkg_prefix = "package://", file_prefix = "file://";
  if (uri.rfind(pkg_prefix, 0) == 0) {
    const std::string rest = uri.substr(pkg_prefix.size());
    const auto slash = rest.find('/');
    const std::string pkg = rest.substr(0, slash);
    const std::string inner = slash == std::string::npos ? "" : rest.substr(slash + 1);
    for (const auto& dir : options.package_dirs) {
      const fs::path d(dir);
      if (is_file(d / pkg / inner)) return fs::absolute(d / pkg / inner).string();
      if ((d.filename() == pkg || package_xml_names(d, pkg)) && is_file(d / inner))
        return fs::absolute(d / inner).string();
    }
    throw UrdfError(where + ": mesh \"" + uri + "\" not found; package \"" + pkg +
                    "\" was searched in package_dirs (" +
                    std::to_string(options.package_dirs.size()) +
                    " given). Pass package_dirs=[...] naming the folder that holds \"" + pkg +
                    "\" or the package folder itself.");
  }
  fs::path p =
      uri.rfind(file_prefix, 0) == 0 ? fs::path(uri.substr(file_prefix.size())) : fs::path(uri);
  if (p.is_relative()) p = fs::path(base_dir) / p;
  if (!is_file(p)) throw UrdfError(where + ": mesh file \"" + p.string() + "\" does not exist");
  return fs::absolute(p).lexically_normal().string();
}

std::string close_names(const std::string& name, const std::map<std::string, int>& known) {
  std::vector<std::string> hits;
  std::string lower_name = name;
  std::transform(lower_name.begin(), lower_name.end(), lower_name.begin(), ::tolower);
  for (const auto& kv : known) {
    std::string k = kv.first;
    std::transform(k.begin(), k.end(), k.begin(), ::tolower);
    if (k.find(lower_name) != std::string::npos || lower_name.find(k) != std::string::npos)
      hits.push_back(kv.first);
  }
  std::ostringstream out;
  if (!hits.empty()) {
    out << "; did you mean";
    for (const auto& h : hits) out << " " << h;
  } else {
    out << "; known links:";
    int n = 0;
    for (const auto& kv : known) {
      if (n++ == 12) {
        out << " ...";
        break;
      }
      out << " " << kv.first;
    }
  }
  return out.str();
}

}  // namespace

class UrdfConverter {
 public:
  UrdfConverter(const urdf::ModelInterface& urdf, const RobotModelOptions& options,
                const std::string& source, const std::string& base_dir,
                std::map<std::string, LinkXml> xml_links, std::string console)
      : urdf_(urdf),
        options_(options),
        source_(source),
        base_dir_(base_dir),
        xml_links_(std::move(xml_links)),
        console_(std::move(console)) {}

  RobotModel convert() {
    RobotModel m;
    m.name_ = urdf_.getName();
    m.source_ = source_;
    m.options_ = options_;
    check_one_parent_each();
    add_links(m);
    add_tcp_links(m);
    assign_arm_joints(m);
    build_chains(m);
    rebase(m);
    return m;
  }

 private:
  /// A link that is the child of two joints is not a tree: urdfdom keeps the last joint as its
  /// parent but lists it under both parent links, so it would be added twice.
  void check_one_parent_each() const {
    std::map<std::string, std::string> parent_joint;  // child link -> the first joint seen
    for (const auto& [name, joint] : urdf_.joints_) {
      if (!joint) continue;
      const auto [it, added] = parent_joint.emplace(joint->child_link_name, name);
      if (!added) {
        const auto& other = urdf_.joints_.at(it->second);
        throw UrdfError(source_ + ": link \"" + joint->child_link_name +
                        "\" has two parents: it is the child of joint \"" + it->second +
                        "\" (parent link \"" + other->parent_link_name + "\") and of joint \"" +
                        name + "\" (parent link \"" + joint->parent_link_name +
                        "\"); a URDF must be a tree");
      }
    }
  }

  void add_links(RobotModel& m) {
    // Breadth-first from the root so every parent precedes its children.
    std::vector<urdf::LinkConstSharedPtr> queue = {urdf_.getRoot()};
    for (std::size_t i = 0; i < queue.size(); ++i) {
      const auto& link = queue[i];
      LinkInfo info;
      info.name = link->name;
      if (const auto& joint = link->parent_joint) {
        info.parent = m.link_by_name_.at(joint->parent_link_name);
        info.joint_name = joint->name;
        info.T_parent_joint = to_eigen(joint->parent_to_joint_origin_transform);
        info.axis = Eigen::Vector3d(joint->axis.x, joint->axis.y, joint->axis.z);
        info.joint_type = joint_type(*joint);
        if (info.joint_type != JointType::Fixed) check_axis_and_limits(*joint, info);
      }
      const auto& cols = link->collision_array;
      const auto& visuals = link->visual_array;
      const auto it = xml_links_.find(link->name);
      const LinkXml none;
      const LinkXml& xml = it == xml_links_.end() ? none : it->second;
      require_all_read(link->name, "collision", cols.size(), xml.collisions);
      require_all_read(link->name, "visual", visuals.size(), xml.visuals.size());
      for (std::size_t k = 0; k < cols.size(); ++k) {
        const std::string where = element_name(*link, "collision", k, cols.size());
        if (!cols[k]->geometry) throw UrdfError(where + " has no geometry");
        info.collision.push_back(
            geometry(*cols[k]->geometry, cols[k]->origin, where, /*resolve_or_throw=*/true));
      }
      for (std::size_t k = 0; k < visuals.size(); ++k)
        info.visual.push_back(
            visual(*link, *visuals[k], xml.visuals[k], static_cast<int>(k), visuals.size()));
      m.link_by_name_[info.name] = static_cast<int>(m.links_.size());
      m.links_.push_back(std::move(info));
      for (const auto& child : link->child_links) queue.push_back(child);
    }
  }

  /// A TCP link below each tip whose T_tip_tcp is not the identity: a fixed joint, no geometry.
  void add_tcp_links(RobotModel& m) const {
    for (int a = 0; a < 2; ++a) {
      const std::string arm = to_string(Arm(a));
      const std::string& tip = options_.tip_links[a];
      const int tip_index = require_link(m, tip, arm + " tip");
      // Re-checked as a matrix: an Isometry3d can hold any 4x4 (NaN, a scaled rotation).
      const Eigen::Isometry3d T =
          to_isometry(options_.T_tip_tcp[a].matrix(), "T_tip_tcp of the " + arm + " arm (tcp)");
      if (T.matrix() == Eigen::Matrix4d::Identity()) {
        m.tcp_links_[a] = tip;
        continue;
      }
      std::string name = tip + "_tcp";
      while (m.link_by_name_.count(name)) name += "_";
      LinkInfo info;
      info.name = name;
      info.parent = tip_index;
      info.joint_name = name + "_joint";
      info.T_parent_joint = T;
      m.link_by_name_[name] = static_cast<int>(m.links_.size());
      m.links_.push_back(std::move(info));
      m.tcp_links_[a] = name;
    }
  }

  JointType joint_type(const urdf::Joint& j) const {
    switch (j.type) {
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::CONTINUOUS:
        return JointType::Revolute;
      case urdf::Joint::PRISMATIC:
        return JointType::Prismatic;
      case urdf::Joint::FIXED:
        return JointType::Fixed;
      default:
        throw UrdfError(source_ + ": joint \"" + j.name +
                        "\" has an unsupported type (only revolute, continuous, prismatic and "
                        "fixed joints are supported)");
    }
  }

  void check_axis_and_limits(const urdf::Joint& j, LinkInfo& info) const {
    const double n = info.axis.norm();
    if (!std::isfinite(n) || n < 1e-9)
      throw UrdfError(source_ + ": joint \"" + j.name + "\" has a zero or non-finite <axis>");
    info.axis /= n;
    if (!j.limits) return;
    const double lower = j.limits->lower, upper = j.limits->upper;
    const auto fail = [&](const std::string& why) {
      std::ostringstream msg;
      msg << source_ << ": joint \"" << j.name << "\" <limit lower=\"" << lower << "\" upper=\""
          << upper << "\" velocity=\"" << j.limits->velocity << "\">: " << why;
      throw UrdfError(msg.str());
    };
    // urdfdom 3 rejects "inf"/"nan" text itself; other versions may not.
    if (!std::isfinite(j.limits->velocity)) fail("velocity is not a finite number");
    if (j.type == urdf::Joint::CONTINUOUS) return;  // limits are ignored: [-pi, pi] is used
    if (!std::isfinite(lower) || !std::isfinite(upper)) fail("lower/upper is not a finite number");
    if (!(lower <= upper)) fail("the limit is inverted (lower > upper)");
    // Every consumer samples or interpolates over upper - lower (IK seeds, the motion planner,
    // joint margins): a span that overflows a double is no real joint.
    if (!std::isfinite(upper - lower))
      fail(
          "the span upper - lower overflows a double; give the joint's real range (for an "
          "unlimited revolute joint use type=\"continuous\")");
  }

  void require_all_read(const std::string& link, const std::string& kind, std::size_t read,
                        std::size_t in_xml) const {
    if (read == in_xml) return;
    std::ostringstream msg;
    msg << source_ << ": link \"" << link << "\" has " << in_xml << " <" << kind
        << "> elements but urdfdom read only " << read << ": <" << kind << "> " << read + 1
        << " and later were dropped"
        << (console_.empty() ? std::string(".") : "; urdfdom said:\n" + console_);
    throw UrdfError(msg.str());
  }

  std::string element_name(const urdf::Link& link, const std::string& kind, std::size_t index,
                           std::size_t count) const {
    return source_ + ": link \"" + link.name + "\" <" + kind + "> " + std::to_string(index + 1) +
           " of " + std::to_string(count);
  }

  /// The shape of a <collision> or <visual>. A mesh whose file is not found throws when
  /// `resolve_or_throw`, else leaves mesh_path empty and says why in `mesh_error`.
  LinkGeometry geometry(const urdf::Geometry& geom, const urdf::Pose& origin,
                        const std::string& where, bool resolve_or_throw,
                        std::string* mesh_error = nullptr) const {
    LinkGeometry g;
    g.T_link_geom = to_eigen(origin);
    switch (geom.type) {
      case urdf::Geometry::BOX: {
        const auto& b = static_cast<const urdf::Box&>(geom);
        g.kind = LinkGeometry::Kind::Box;
        g.box_size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(geom);
        g.kind = LinkGeometry::Kind::Cylinder;
        g.radius = c.radius;
        g.length = c.length;
        break;
      }
      case urdf::Geometry::SPHERE: {
        g.kind = LinkGeometry::Kind::Sphere;
        g.radius = static_cast<const urdf::Sphere&>(geom).radius;
        break;
      }
      case urdf::Geometry::MESH: {
        const auto& mesh = static_cast<const urdf::Mesh&>(geom);
        g.kind = LinkGeometry::Kind::Mesh;
        g.mesh_scale = Eigen::Vector3d(mesh.scale.x, mesh.scale.y, mesh.scale.z);
        if (resolve_or_throw) {
          g.mesh_path = resolve_mesh(mesh.filename, options_, base_dir_, where);
        } else {
          try {
            g.mesh_path = resolve_mesh(mesh.filename, options_, base_dir_, where);
          } catch (const UrdfError& e) {
            *mesh_error = e.what();
          }
        }
        break;
      }
    }
    return g;
  }

  LinkVisual visual(const urdf::Link& link, const urdf::Visual& vis, const VisualMaterial& xml,
                    int index, std::size_t count) const {
    const std::string where = element_name(link, "visual", index, count);
    if (!vis.geometry) throw UrdfError(where + " has no geometry");
    LinkVisual v;
    v.name = vis.name;
    v.geometry = geometry(*vis.geometry, vis.origin, where, false, &v.mesh_error);
    if (vis.geometry->type == urdf::Geometry::MESH)
      v.mesh_uri = static_cast<const urdf::Mesh&>(*vis.geometry).filename;
    v.material = xml.name;
    v.has_color = xml.has_color;
    v.rgba = xml.rgba;
    return v;
  }

  std::vector<int> path_to_root(const RobotModel& m, int link) const {
    std::vector<int> path;
    for (int i = link; i >= 0; i = m.links_[i].parent) path.push_back(i);
    return path;  // tip first
  }

  int require_link(const RobotModel& m, const std::string& name, const std::string& role) const {
    auto it = m.link_by_name_.find(name);
    if (it == m.link_by_name_.end())
      throw UrdfError(source_ + ": " + role + " link \"" + name + "\" is not in the URDF" +
                      close_names(name, m.link_by_name_));
    return it->second;
  }

  // Arm joints: movable joints between the base and each tip that the other arm does not share.
  void assign_arm_joints(RobotModel& m) {
    const int base = require_link(m, options_.base_link, "base");
    std::array<std::vector<int>, 2> paths;
    for (int a = 0; a < 2; ++a) {
      paths[a] = path_to_root(m, m.link_by_name_.at(m.tcp_links_[a]));
      if (std::find(paths[a].begin(), paths[a].end(), base) == paths[a].end())
        throw UrdfError(source_ + ": tip link \"" + options_.tip_links[a] +
                        "\" is not below the base link \"" + options_.base_link + "\"");
      paths[a].erase(std::find(paths[a].begin(), paths[a].end(), base), paths[a].end());
    }
    for (const auto& kv : options_.held_joints) {
      bool found = false;
      for (const auto& l : m.links_) found = found || l.joint_name == kv.first;
      if (!found) throw InputError("held joint \"" + kv.first + "\" is not a joint of " + source_);
    }
    m.link_arm_.assign(m.links_.size(), -1);
    for (int a = 0; a < 2; ++a) {
      const std::set<int> other(paths[1 - a].begin(), paths[1 - a].end());
      std::vector<int> arm_links;
      for (auto it = paths[a].rbegin(); it != paths[a].rend(); ++it) {
        const LinkInfo& l = m.links_[*it];
        if (l.joint_type == JointType::Fixed || other.count(*it) ||
            options_.held_joints.count(l.joint_name))
          continue;
        arm_links.push_back(*it);
      }
      if (arm_links.size() != kArmDof) {
        std::ostringstream msg;
        msg << source_ << ": the " << to_string(Arm(a)) << " arm chain from \""
            << options_.base_link << "\" to \"" << options_.tip_links[a] << "\" has "
            << arm_links.size() << " movable joints (";
        for (int i : arm_links) msg << " " << m.links_[i].joint_name;
        msg << " ); dualasm needs exactly 6 per arm. Hold extra joints with held_joints.";
        throw UrdfError(msg.str());
      }
      for (int k = 0; k < kArmDof; ++k) {
        LinkInfo& l = m.links_[arm_links[k]];
        l.q_index = arm_offset(Arm(a)) + k;
        m.joint_names_[a].push_back(l.joint_name);
        const auto joint = urdf_.getJoint(l.joint_name);
        const bool limited = joint->limits && joint->type != urdf::Joint::CONTINUOUS;
        m.lower_[a][k] = limited ? joint->limits->lower : -M_PI;
        m.upper_[a][k] = limited ? joint->limits->upper : M_PI;
        m.velocity_[a][k] =
            joint->limits && joint->limits->velocity > 0 ? joint->limits->velocity : 1.0;
      }
    }
    // A link moves with an arm when an arm joint is on its path to the root.
    for (std::size_t i = 0; i < m.links_.size(); ++i)
      for (int j = static_cast<int>(i); j >= 0; j = m.links_[j].parent)
        if (m.links_[j].q_index >= 0) {
          m.link_arm_[i] = m.links_[j].q_index / kArmDof;
          break;
        }
    for (auto& l : m.links_) {
      if (l.joint_type == JointType::Fixed || l.q_index >= 0) continue;
      auto it = options_.held_joints.find(l.joint_name);
      l.held_value = it == options_.held_joints.end() ? 0.0 : it->second;
      check_held_value(l);
    }
  }

  void check_held_value(const LinkInfo& l) const {
    const auto joint = urdf_.getJoint(l.joint_name);
    if (!std::isfinite(l.held_value))
      throw InputError("held joint \"" + l.joint_name + "\" value is not finite");
    if (joint->limits && joint->type != urdf::Joint::CONTINUOUS &&
        (l.held_value < joint->limits->lower || l.held_value > joint->limits->upper)) {
      std::ostringstream msg;
      msg << "held joint \"" << l.joint_name << "\" value " << l.held_value
          << " is outside its limits [" << joint->limits->lower << ", " << joint->limits->upper
          << "]";
      throw InputError(msg.str());
    }
  }

  void build_chains(RobotModel& m) {
    const int base = m.link_by_name_.at(options_.base_link);
    for (int a = 0; a < 2; ++a) {
      std::vector<int> path = path_to_root(m, m.link_by_name_.at(m.tcp_links_[a]));
      path.erase(std::find(path.begin(), path.end(), base), path.end());
      KDL::Chain chain;
      for (auto it = path.rbegin(); it != path.rend(); ++it) {
        const LinkInfo& l = m.links_[*it];
        const KDL::Frame origin = to_kdl(l.T_parent_joint);
        if (l.q_index >= 0) {
          const KDL::Vector axis = origin.M * KDL::Vector(l.axis.x(), l.axis.y(), l.axis.z());
          const auto type =
              l.joint_type == JointType::Revolute ? KDL::Joint::RotAxis : KDL::Joint::TransAxis;
          chain.addSegment(
              KDL::Segment(l.name, KDL::Joint(l.joint_name, origin.p, axis, type), origin));
        } else {
          const KDL::Frame held =
              to_kdl(l.T_parent_joint * joint_motion(l.joint_type, l.axis, l.held_value));
          chain.addSegment(KDL::Segment(l.name, KDL::Joint(l.joint_name, KDL::Joint::None), held));
        }
      }
      m.chains_[a] = chain;
    }
  }

  // Express everything relative to the base link: the root may be a "world" link above it.
  void rebase(RobotModel& m) {
    const int base = m.link_by_name_.at(options_.base_link);
    for (int i = base; i >= 0; i = m.links_[i].parent)
      if (m.links_[i].q_index >= 0)
        throw UrdfError(source_ + ": the base link \"" + options_.base_link +
                        "\" moves with an arm joint");
  }

  const urdf::ModelInterface& urdf_;
  const RobotModelOptions& options_;
  std::string source_, base_dir_;
  std::map<std::string, LinkXml> xml_links_;  ///< per link, what the XML holds
  std::string console_;                       ///< what urdfdom logged while parsing
};

RobotModel RobotModel::from_urdf_string(const std::string& xml, const RobotModelOptions& options,
                                        const std::string& source, const std::string& base_dir) {
  // TinyXML (under urdfdom, and check_link_xml) recurses once per nested element: 60,000
  // nested elements overflow the stack. Measured first, without recursion.
  const std::size_t depth = xml_max_depth(xml);
  if (depth > kMaxXmlDepth)
    throw UrdfError(source + ": XML elements nested " + std::to_string(depth) +
                    " deep, more than the " + std::to_string(kMaxXmlDepth) +
                    " accepted (deeper nesting would overflow the stack in the XML parser)");
  std::string console;
  const auto urdf = parse_urdf(xml, source, console);
  auto xml_links = check_link_xml(xml, source);
  return UrdfConverter(*urdf, options, source, base_dir, std::move(xml_links), std::move(console))
      .convert();
}

RobotModel RobotModel::from_urdf_file(const std::string& path, const RobotModelOptions& options) {
  std::ifstream in(path);
  if (!in) throw UrdfError("URDF file \"" + path + "\" cannot be opened (missing or unreadable)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const fs::path p = fs::absolute(path);
  return from_urdf_string(buffer.str(), options, path, p.parent_path().string());
}

bool RobotModel::within_limits(Arm arm, const Vector6& q, double tol) const {
  const int a = arm_index(arm);
  return ((q.array() >= lower_[a].array() - tol) && (q.array() <= upper_[a].array() + tol)).all();
}

Eigen::Isometry3d RobotModel::fk(Arm arm, const Vector6& q) const {
  require_finite(q, std::string(to_string(arm)) + " arm q");
  // Walk the tip's path; cheap enough and independent of KDL scratch objects.
  Vector12 q12 = Vector12::Zero();
  q12.segment<kArmDof>(arm_offset(arm)) = q;
  return link_pose(tcp_link(arm), q12);
}

int RobotModel::link_index(const std::string& link) const {
  auto it = link_by_name_.find(link);
  if (it == link_by_name_.end())
    throw InputError("unknown link \"" + link + "\"" + close_names(link, link_by_name_));
  return it->second;
}

void RobotModel::link_poses(const Vector12& q12, std::vector<Eigen::Isometry3d>& out) const {
  out.resize(links_.size());
  for (std::size_t i = 0; i < links_.size(); ++i) {
    const LinkInfo& l = links_[i];
    if (l.parent < 0) {
      out[i] = Eigen::Isometry3d::Identity();
      continue;
    }
    const double q = l.q_index >= 0 ? q12[l.q_index] : l.held_value;
    out[i] = out[l.parent] * l.T_parent_joint;
    if (l.joint_type != JointType::Fixed) out[i] = out[i] * joint_motion(l.joint_type, l.axis, q);
  }
  // Re-express in the base frame (identity when the base is the URDF root).
  const int base = link_by_name_.at(options_.base_link);
  if (base != 0) {
    const Eigen::Isometry3d T_base_root = out[base].inverse();
    for (auto& T : out) T = T_base_root * T;
  }
}

Eigen::Isometry3d RobotModel::link_pose(const std::string& link, const Vector12& q12) const {
  const int target = link_index(link);
  require_finite(q12, "q12");
  const auto pose_in_root = [&](int index) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int i = index; links_[i].parent >= 0; i = links_[i].parent) {
      const LinkInfo& l = links_[i];
      const double q = l.q_index >= 0 ? q12[l.q_index] : l.held_value;
      T = l.T_parent_joint * joint_motion(l.joint_type, l.axis, q) * T;
    }
    return T;
  };
  const int base = link_by_name_.at(options_.base_link);
  const Eigen::Isometry3d T_root_link = pose_in_root(target);
  return base == 0 ? T_root_link : pose_in_root(base).inverse() * T_root_link;
}

}  // namespace dualasm
