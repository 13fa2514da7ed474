#include "dualasm/collision/collision_scene.h"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "bvh_collide.h"
#include "dualasm/core/errors.h"
#include "dualasm/core/parallel.h"
#include "fcl_types.h"

namespace dualasm {

namespace {

enum class ShapeKind { Mesh, Box, Sphere, Cylinder };

/// One collision geometry of a body, in the body frame.
struct Shape {
  ShapeKind kind = ShapeKind::Mesh;
  std::shared_ptr<fcl::CollisionGeometryd> geom;
  std::shared_ptr<const CollisionMesh> mesh;  ///< Mesh only
  Eigen::Isometry3d T_body_shape = Eigen::Isometry3d::Identity();
  /// Centre of the bounding sphere and of the bounding box (shape frame).
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
  Eigen::Vector3d half = Eigen::Vector3d::Zero();     ///< Box half extents
  Eigen::Vector3d bb_half = Eigen::Vector3d::Zero();  ///< bounding box half extents at center
  Eigen::Vector3d probe = Eigen::Vector3d::Zero();    ///< a point of the solid, shape frame
  bool closed = false;                                ///< has an inside (closed mesh)
  int body = -1;
};

enum class BodyKind { Table, Object, Link, Hand };

struct Body {
  std::string name;
  BodyKind kind = BodyKind::Object;
  int arm = -1;   ///< arm a link or hand moves with, -1 body / static
  int link = -1;  ///< RobotModel link index (Link)
  int first_shape = 0, num_shapes = 0;
  int priority = 0;  ///< lower = checked earlier (closer to the hands)
  bool is_static() const { return kind == BodyKind::Table || kind == BodyKind::Object; }
};

Shape mesh_shape(std::shared_ptr<const CollisionMesh> mesh) {
  Shape s;
  s.kind = ShapeKind::Mesh;
  s.geom = std::shared_ptr<fcl::CollisionGeometryd>(mesh, mesh->fcl().bvh.get());
  s.center = mesh->sphere_center();
  s.radius = mesh->sphere_radius();
  s.bb_half = 0.5 * (mesh->aabb_max() - mesh->aabb_min());
  s.probe = mesh->mesh().vertices.row(mesh->mesh().faces(0, 0)).transpose();
  s.closed = mesh->diagnostics().closed();
  s.mesh = std::move(mesh);
  return s;
}

Shape box_shape(const Eigen::Vector3d& size) {
  Shape s;
  s.kind = ShapeKind::Box;
  s.geom = std::make_shared<fcl::Boxd>(size.x(), size.y(), size.z());
  s.half = 0.5 * size;
  s.bb_half = s.half;
  s.radius = s.half.norm();
  return s;
}

/// Rotate v by R^T (the inverse rotation) after subtracting t: T^-1 * p without forming T^-1.
inline Eigen::Vector3d inverse_apply(const Eigen::Isometry3d& T, const Eigen::Vector3d& p) {
  return T.linear().transpose() * (p - T.translation());
}

/// Whether two oriented boxes (half extents ea, eb; rotations Ra, Rb; centres ca, cb, world)
/// overlap: the 15-axis separating-axis test (Gottschalk et al.). Exact for boxes.
bool obb_overlap(const Eigen::Matrix3d& Ra, const Eigen::Vector3d& ca, const Eigen::Vector3d& ea,
                 const Eigen::Matrix3d& Rb, const Eigen::Vector3d& cb, const Eigen::Vector3d& eb) {
  const Eigen::Matrix3d R = Ra.transpose() * Rb;  // b's axes in a's frame
  const Eigen::Vector3d t = Ra.transpose() * (cb - ca);
  const Eigen::Matrix3d A = R.cwiseAbs().array() + 1e-12;
  for (int i = 0; i < 3; ++i)
    if (std::abs(t[i]) > ea[i] + A.row(i).dot(eb)) return false;
  for (int j = 0; j < 3; ++j)
    if (std::abs(t.dot(R.col(j))) > A.col(j).dot(ea) + eb[j]) return false;
  for (int i = 0; i < 3; ++i) {
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = ea[i1] * A(i2, j) + ea[i2] * A(i1, j);
      const double rb = eb[j1] * A(i, j2) + eb[j2] * A(i, j1);
      if (std::abs(t[i2] * R(i1, j) - t[i1] * R(i2, j)) > ra + rb) return false;
    }
  }
  return true;
}

/// Box (solid) vs mesh: 0 apart, 1 overlapping, -1 undecided (ask FCL).
int box_vs_mesh(const Shape& box, const Eigen::Isometry3d& T_world_box, const Shape& mesh,
                const Eigen::Isometry3d& T_world_mesh) {
  const Eigen::Isometry3d T_box_mesh = T_world_box.inverse(Eigen::Isometry) * T_world_mesh;
  const CollisionMesh& m = *mesh.mesh;
  const Eigen::Vector3d c = 0.5 * (m.aabb_max() + m.aabb_min());
  const Eigen::Vector3d e = 0.5 * (m.aabb_max() - m.aabb_min());
  const Eigen::Vector3d cb = T_box_mesh * c;
  const Eigen::Vector3d eb = T_box_mesh.linear().cwiseAbs() * e;
  // Separating axis among the box's face normals: exact proof of separation.
  if (((cb - eb).array() > box.half.array()).any() || ((cb + eb).array() < -box.half.array()).any())
    return 0;
  if (((cb + eb).array() <= box.half.array()).all() &&
      ((cb - eb).array() >= -box.half.array()).all())
    return 1;  // the mesh's bounding box, hence the mesh, is inside the solid box
  const auto& V = m.mesh().vertices;
  if (V.rows() <= 96) {
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      const Eigen::Vector3d v = T_box_mesh * Eigen::Vector3d(V.row(i).transpose());
      if ((v.array().abs() < box.half.array()).all()) return 1;  // a vertex inside the solid
    }
  }
  return -1;
}

std::uint64_t pair_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) |
         static_cast<std::uint32_t>(b);
}

void require_finite_pose(const Eigen::Isometry3d& T, const std::string& what) {
  if (!T.matrix().allFinite()) throw InputError(what + " has non-finite entries (NaN or inf)");
}

}  // namespace

struct CollisionScene::Impl {
  std::shared_ptr<const RobotModel> robot;
  std::shared_ptr<const HandModel> hand;
  CollisionSceneOptions options;

  // Sources, kept so that the derived tables can be rebuilt after any set-up change.
  struct LinkSource {
    int link;
    std::vector<Shape> shapes;
    std::vector<std::string> warnings;
  };
  std::vector<LinkSource> link_sources;
  struct ObjectSource {
    std::string name;
    std::shared_ptr<const CollisionMesh> mesh;
    Eigen::Isometry3d T_world_obj;
  };
  std::vector<ObjectSource> objects;
  bool has_table = false;
  Eigen::Vector3d table_size = Eigen::Vector3d::Zero();
  Eigen::Isometry3d T_world_table = Eigen::Isometry3d::Identity();
  std::set<std::pair<std::string, std::string>> user_allowed;

  // Derived by rebuild().
  std::vector<Body> bodies;
  std::vector<Shape> shapes;
  std::vector<Eigen::Isometry3d> static_pose;  ///< world pose of static shapes (identity else)
  std::unordered_map<std::string, int> body_index;
  std::vector<char> allowed;  ///< bodies × bodies
  std::array<int, 2> hand_body = {-1, -1};
  std::array<int, 2> tcp_link = {-1, -1};
  int table_body = -1;
  struct ShapePair {
    int a, b;
  };
  std::vector<ShapePair> state_pairs;  ///< robot / hands vs each other and static bodies

  bool is_allowed(int a, int b) const {
    return allowed[static_cast<std::size_t>(a) * bodies.size() + static_cast<std::size_t>(b)] != 0;
  }

  // ---------------------------------------------------------------- set-up
  void load_robot() {
    if (!robot) return;
    const auto& links = robot->links();
    for (std::size_t i = 0; i < links.size(); ++i) {
      LinkSource src;
      src.link = static_cast<int>(i);
      for (const auto& g : links[i].collision) {
        Shape s;
        switch (g.kind) {
          case LinkGeometry::Kind::Box:
            s = box_shape(g.box_size);
            break;
          case LinkGeometry::Kind::Sphere:
            s.kind = ShapeKind::Sphere;
            s.geom = std::make_shared<fcl::Sphered>(g.radius);
            s.radius = g.radius;
            s.bb_half = Eigen::Vector3d::Constant(g.radius);
            break;
          case LinkGeometry::Kind::Cylinder:
            s.kind = ShapeKind::Cylinder;
            s.geom = std::make_shared<fcl::Cylinderd>(g.radius, g.length);
            s.radius = std::hypot(g.radius, 0.5 * g.length);
            s.bb_half = Eigen::Vector3d(g.radius, g.radius, 0.5 * g.length);
            break;
          case LinkGeometry::Kind::Mesh: {
            const std::string what = "link \"" + links[i].name + "\" mesh \"" + g.mesh_path + "\"";
            TriangleMesh mesh;
            try {
              mesh = load_mesh(g.mesh_path, 1.0);
            } catch (const MeshError& e) {
              throw MeshError("link \"" + links[i].name + "\": " + e.what());
            }
            for (int k = 0; k < 3; ++k) mesh.vertices.col(k) *= g.mesh_scale[k];
            auto cm = MeshCache::global().get(mesh, what);
            if (!cm->diagnostics().clean())
              src.warnings.push_back(g.mesh_path + ": " + cm->diagnostics().summary());
            s = mesh_shape(std::move(cm));
            break;
          }
        }
        s.T_body_shape = g.T_link_geom;
        src.shapes.push_back(std::move(s));
      }
      if (!src.shapes.empty()) link_sources.push_back(std::move(src));
    }
    for (Arm arm : {Arm::Right, Arm::Left})
      tcp_link[arm_index(arm)] = robot->link_index(robot->tcp_link(arm));
  }

  int add_body(Body body, std::vector<Shape> body_shapes) {
    body.first_shape = static_cast<int>(shapes.size());
    body.num_shapes = static_cast<int>(body_shapes.size());
    const int index = static_cast<int>(bodies.size());
    for (auto& s : body_shapes) {
      s.body = index;
      shapes.push_back(std::move(s));
    }
    body_index[body.name] = index;
    bodies.push_back(std::move(body));
    return index;
  }

  /// The link at the root of the rigid group of `link` (joined to it by non-arm joints only).
  int rigid_root(int link) const {
    const auto& links = robot->links();
    while (links[static_cast<std::size_t>(link)].q_index < 0 &&
           links[static_cast<std::size_t>(link)].parent >= 0)
      link = links[static_cast<std::size_t>(link)].parent;
    return link;
  }

  void rebuild() {
    bodies.clear();
    shapes.clear();
    body_index.clear();
    hand_body = {-1, -1};
    table_body = -1;

    std::vector<int> link_body(robot ? robot->links().size() : 0, -1);
    for (const auto& src : link_sources) {
      Body b;
      const auto& info = robot->links()[static_cast<std::size_t>(src.link)];
      b.name = info.name;
      b.kind = BodyKind::Link;
      b.link = src.link;
      b.arm = robot->link_arm(src.link);
      // Priority: the number of arm joints between the link and its arm's tip (5 at the
      // shoulder, 0 at the wrist); body links last.
      b.priority = 8;
      for (int l = src.link; l >= 0; l = robot->links()[static_cast<std::size_t>(l)].parent) {
        const int qi = robot->links()[static_cast<std::size_t>(l)].q_index;
        if (qi >= 0) {
          b.priority = kArmDof - 1 - qi % kArmDof;
          break;
        }
      }
      link_body[static_cast<std::size_t>(src.link)] = add_body(b, src.shapes);
    }
    if (hand) {
      for (Arm arm : {Arm::Right, Arm::Left}) {
        Body b;
        b.name = hand_name(arm);
        b.kind = BodyKind::Hand;
        b.arm = arm_index(arm);
        b.priority = -1;
        hand_body[arm_index(arm)] = add_body(b, hand_shapes());
      }
    }
    if (has_table) {
      Body b;
      b.name = "table";
      b.kind = BodyKind::Table;
      Shape s = box_shape(table_size);
      table_body = add_body(b, {s});
    }
    for (const auto& o : objects) {
      Body b;
      b.name = o.name;
      b.kind = BodyKind::Object;
      add_body(b, {mesh_shape(o.mesh)});
    }
    static_pose.assign(shapes.size(), Eigen::Isometry3d::Identity());
    for (const auto& b : bodies) {
      if (!b.is_static()) continue;
      const Eigen::Isometry3d T =
          b.kind == BodyKind::Table ? T_world_table : object(b.name).T_world_obj;
      for (int s = b.first_shape; s < b.first_shape + b.num_shapes; ++s)
        static_pose[static_cast<std::size_t>(s)] =
            T * shapes[static_cast<std::size_t>(s)].T_body_shape;
    }

    // Allowed-collision matrix.
    const std::size_t nb = bodies.size();
    allowed.assign(nb * nb, 0);
    const auto allow_bodies = [&](int a, int b) {
      allowed[static_cast<std::size_t>(a) * nb + static_cast<std::size_t>(b)] = 1;
      allowed[static_cast<std::size_t>(b) * nb + static_cast<std::size_t>(a)] = 1;
    };
    for (std::size_t i = 0; i < nb; ++i) allow_bodies(static_cast<int>(i), static_cast<int>(i));
    if (robot) {
      const auto& links = robot->links();
      // Links with geometry in the rigid group of `link`.
      const auto group_bodies = [&](int link) {
        std::vector<int> out;
        const int root = rigid_root(link);
        for (std::size_t l = 0; l < links.size(); ++l)
          if (link_body[l] >= 0 && rigid_root(static_cast<int>(l)) == root)
            out.push_back(link_body[l]);
        return out;
      };
      for (const auto& src : link_sources) {
        const int a = link_body[static_cast<std::size_t>(src.link)];
        // Rigidly joined links never move relative to each other.
        for (int b : group_bodies(src.link)) allow_bodies(a, b);
        // Adjacent: the nearest ancestor group that carries geometry, across one arm joint.
        const int root = rigid_root(src.link);
        for (int p = links[static_cast<std::size_t>(root)].parent; p >= 0;
             p = links[static_cast<std::size_t>(rigid_root(p))].parent) {
          const auto g = group_bodies(p);
          for (int b : g) allow_bodies(a, b);
          if (!g.empty()) break;
        }
      }
      for (int arm = 0; arm < 2; ++arm) {
        if (hand_body[arm] < 0) continue;
        // The hand is mounted on its TCP's rigid group (the flange) and on the group before it
        // when the TCP group has no geometry.
        int p = tcp_link[arm];
        for (; p >= 0; p = links[static_cast<std::size_t>(rigid_root(p))].parent) {
          const auto g = group_bodies(p);
          for (int b : g) allow_bodies(hand_body[arm], b);
          if (!g.empty()) break;
        }
      }
    }
    for (const auto& ab : user_allowed)
      allow_bodies(body_index.at(ab.first), body_index.at(ab.second));

    // Pairs checked for every state, closest to the hands first.
    struct Candidate {
      int priority;
      ShapePair pair;
    };
    std::vector<Candidate> candidates;
    for (std::size_t i = 0; i < nb; ++i)
      for (std::size_t j = i + 1; j < nb; ++j) {
        const Body& a = bodies[i];
        const Body& b = bodies[j];
        if (is_allowed(static_cast<int>(i), static_cast<int>(j))) continue;
        if (a.is_static() && b.is_static()) continue;
        const bool a_fixed = a.is_static() || (a.kind == BodyKind::Link && a.arm < 0);
        const bool b_fixed = b.is_static() || (b.kind == BodyKind::Link && b.arm < 0);
        if (a_fixed && b_fixed) continue;  // body links vs the table and parts never change
        const int pa = a.is_static() ? 0 : a.priority, pb = b.is_static() ? 0 : b.priority;
        for (int sa = a.first_shape; sa < a.first_shape + a.num_shapes; ++sa)
          for (int sb = b.first_shape; sb < b.first_shape + b.num_shapes; ++sb)
            candidates.push_back({pa + pb, {sa, sb}});
      }
    std::stable_sort(
        candidates.begin(), candidates.end(),
        [](const Candidate& x, const Candidate& y) { return x.priority < y.priority; });
    state_pairs.clear();
    for (const auto& c : candidates) state_pairs.push_back(c.pair);
  }

  /// Hand pieces in check order: fingers first (they reach furthest and collide most often).
  std::vector<std::size_t> hand_order;
  void order_hand() {
    if (!hand) return;
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < hand->size(); ++i)
        if ((hand->piece(i).moves != 0) == (pass == 0)) hand_order.push_back(i);
  }
  std::vector<Shape> hand_shapes() const {
    std::vector<Shape> out;
    for (std::size_t i : hand_order) out.push_back(mesh_shape(hand->piece_mesh(i)));
    return out;
  }

  const ObjectSource& object(const std::string& name) const {
    for (const auto& o : objects)
      if (o.name == name) return o;
    throw InputError("unknown object \"" + name + "\"" + known_objects());
  }
  ObjectSource& object(const std::string& name) {
    return const_cast<ObjectSource&>(static_cast<const Impl*>(this)->object(name));
  }
  std::string known_objects() const {
    std::string s = "; scene objects:";
    if (objects.empty()) return s + " none";
    for (const auto& o : objects) s += " " + o.name;
    return s;
  }
  int require_body(const std::string& name) const {
    auto it = body_index.find(name);
    if (it != body_index.end()) return it->second;
    std::ostringstream msg;
    msg << "unknown scene body \"" << name << "\"; bodies are:";
    int n = 0;
    for (const auto& b : bodies) {
      if (n++ == 40) {
        msg << " ...";
        break;
      }
      msg << " " << b.name;
    }
    throw InputError(msg.str());
  }

  // ---------------------------------------------------------------- narrow phase
  bool collide(const Shape& a, const Eigen::Isometry3d& Ta, const Shape& b,
               const Eigen::Isometry3d& Tb) const {
    return collide(a, Ta, Ta * a.center, b, Tb, Tb * b.center);
  }

  /// Narrow phase with the world centres ca = Ta * a.center, cb = Tb * b.center precomputed:
  /// bounding spheres, then bounding boxes (separating axes; exact for two boxes), then the
  /// box-vs-mesh shortcuts, then FCL, then containment.
  bool collide(const Shape& a, const Eigen::Isometry3d& Ta, const Eigen::Vector3d& ca,
               const Shape& b, const Eigen::Isometry3d& Tb, const Eigen::Vector3d& cb) const {
    const double reach = a.radius + b.radius;
    if ((ca - cb).squaredNorm() > reach * reach) return false;
    if (!obb_overlap(Ta.linear(), ca, a.bb_half, Tb.linear(), cb, b.bb_half)) return false;
    if (a.kind == ShapeKind::Box && b.kind == ShapeKind::Box) return true;
    if (a.kind == ShapeKind::Box && b.kind == ShapeKind::Mesh) {
      const int r = box_vs_mesh(a, Ta, b, Tb);
      if (r >= 0) return r == 1;
    } else if (b.kind == ShapeKind::Box && a.kind == ShapeKind::Mesh) {
      const int r = box_vs_mesh(b, Tb, a, Ta);
      if (r >= 0) return r == 1;
    }
    if (a.kind == ShapeKind::Mesh && b.kind == ShapeKind::Mesh) {
      if (bvh_collide(a.mesh->fcl(), Ta, b.mesh->fcl(), Tb)) return true;
    } else {
      fcl::CollisionRequestd request;  // one contact, no contact details: a yes/no answer
      fcl::CollisionResultd result;
      if (fcl::collide(a.geom.get(), Ta, b.geom.get(), Tb, request, result) > 0) return true;
    }
    if (!options.containment) return false;
    return contains(a, Ta, b, Tb) || contains(b, Tb, a, Ta);
  }

  /// Whether `inner`'s probe point lies inside the closed mesh `outer` (no surface contact).
  static bool contains(const Shape& outer, const Eigen::Isometry3d& T_outer, const Shape& inner,
                       const Eigen::Isometry3d& T_inner) {
    if (!outer.closed) return false;
    return outer.mesh->contains(inverse_apply(T_outer, T_inner * inner.probe));
  }

  /// Whether shapes a and b (world centres ca, cb) come closer than d > 0 m: spheres, then
  /// a's box grown by d (it holds every point within d of a) against b's, then FCL's distance.
  bool within(const Shape& a, const Eigen::Isometry3d& Ta, const Eigen::Vector3d& ca,
              const Shape& b, const Eigen::Isometry3d& Tb, const Eigen::Vector3d& cb,
              double d) const {
    const double reach = a.radius + b.radius + d;
    if ((ca - cb).squaredNorm() > reach * reach) return false;
    if (!obb_overlap(Ta.linear(), ca, a.bb_half.array() + d, Tb.linear(), cb, b.bb_half))
      return false;
    return distance(a, Ta, b, Tb, d) < d;
  }

  double distance(const Shape& a, const Eigen::Isometry3d& Ta, const Shape& b,
                  const Eigen::Isometry3d& Tb, double best) const {
    const double lower = (Ta * a.center - Tb * b.center).norm() - a.radius - b.radius;
    if (lower >= best) return best;
    if (collide(a, Ta, b, Tb)) return 0.0;
    fcl::DistanceRequestd request;
    fcl::DistanceResultd result;
    // FCL keeps a result's distance as the best so far: seeded with `best`, its traversal
    // prunes every volume pair at least that far apart, so it answers "closer than best?".
    if (std::isfinite(best)) result.min_distance = best;
    fcl::distance(a.geom.get(), Ta, b.geom.get(), Tb, request, result);
    return std::min(best, std::max(0.0, result.min_distance));
  }

  // ---------------------------------------------------------------- state posing
  struct Scratch {
    std::vector<Eigen::Isometry3d> links;
    std::vector<Eigen::Isometry3d> pose;  ///< world pose per shape
    std::vector<Eigen::Vector3d> center;  ///< world centre of each shape's bounds
  };

  struct Posed {
    std::array<int, 2> held_body = {-1, -1};
  };

  double width_of(const HeldParts& held, int arm) const {
    const double w = held.jaw_width[static_cast<std::size_t>(arm)];
    if (std::isnan(w)) return hand ? hand->max_width() : 0.0;
    if (hand) hand->check_width(w, std::string(to_string(Arm(arm))) + " jaw_width");
    return w;
  }

  /// Pose every shape for q12 into s.pose; returns which bodies are held by which arm.
  Posed pose_state(const Vector12& q12, const HeldParts& held, Scratch& s) const {
    if (!robot) throw InputError("this collision scene has no robot: full-state queries need one");
    robot->link_poses(q12, s.links);
    s.pose.resize(shapes.size());
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      const Body& b = bodies[static_cast<std::size_t>(shapes[i].body)];
      if (b.kind == BodyKind::Link)
        s.pose[i] = s.links[static_cast<std::size_t>(b.link)] * shapes[i].T_body_shape;
      else if (b.is_static())
        s.pose[i] = static_pose[i];
    }
    Posed posed;
    for (int arm = 0; arm < 2; ++arm) {
      const Eigen::Isometry3d& T_world_tcp = s.links[static_cast<std::size_t>(tcp_link[arm])];
      if (hand_body[arm] >= 0) {
        const double w = width_of(held, arm);
        const Body& hb = bodies[static_cast<std::size_t>(hand_body[arm])];
        for (int k = 0; k < hb.num_shapes; ++k)
          s.pose[static_cast<std::size_t>(hb.first_shape + k)] =
              T_world_tcp * hand->piece_pose(hand_order[static_cast<std::size_t>(k)], w);
      }
      const auto& part = held.part[static_cast<std::size_t>(arm)];
      if (!part) continue;
      const int ob = require_object_body(part->object);
      if (ob == posed.held_body[0])
        throw InputError("object \"" + part->object + "\" is held by both hands");
      posed.held_body[static_cast<std::size_t>(arm)] = ob;
      const Body& b = bodies[static_cast<std::size_t>(ob)];
      for (int k = b.first_shape; k < b.first_shape + b.num_shapes; ++k)
        s.pose[static_cast<std::size_t>(k)] =
            T_world_tcp * part->T_tcp_obj * shapes[static_cast<std::size_t>(k)].T_body_shape;
    }
    s.center.resize(shapes.size());
    for (std::size_t i = 0; i < shapes.size(); ++i) s.center[i] = s.pose[i] * shapes[i].center;
    return posed;
  }

  int require_object_body(const std::string& name) const {
    auto it = body_index.find(name);
    if (it == body_index.end() ||
        bodies[static_cast<std::size_t>(it->second)].kind != BodyKind::Object)
      throw InputError("held part \"" + name + "\" is not a scene object" + known_objects());
    return it->second;
  }

  /// Visit every colliding shape pair of a posed state; `visit(shape_a, shape_b)` returns false
  /// to stop. Returns false when stopped.
  template <typename Visit>
  bool for_each_state_pair(const Posed& posed, const Scratch& s, bool test,
                           const Visit& visit) const {
    const auto held = [&](int body) {
      return body == posed.held_body[0] || body == posed.held_body[1];
    };
    const auto check = [&](int sa, int sb) {
      if (!test) return visit(sa, sb);
      const auto ia = static_cast<std::size_t>(sa), ib = static_cast<std::size_t>(sb);
      if (collide(shapes[ia], s.pose[ia], s.center[ia], shapes[ib], s.pose[ib], s.center[ib]))
        return visit(sa, sb);
      return true;
    };
    for (const auto& p : state_pairs) {
      if (held(shapes[static_cast<std::size_t>(p.a)].body) ||
          held(shapes[static_cast<std::size_t>(p.b)].body))
        continue;
      if (!check(p.a, p.b)) return false;
    }
    // Held parts vs everything but their own hand (and what the matrix allows).
    for (int arm = 0; arm < 2; ++arm) {
      const int hb = posed.held_body[static_cast<std::size_t>(arm)];
      if (hb < 0) continue;
      const Body& held_body = bodies[static_cast<std::size_t>(hb)];
      for (std::size_t o = 0; o < bodies.size(); ++o) {
        const int ob = static_cast<int>(o);
        if (ob == hb || ob == hand_body[arm] || is_allowed(hb, ob)) continue;
        if (arm == 1 && ob == posed.held_body[0]) continue;  // already tested from the right
        const Body& other = bodies[o];
        for (int sa = held_body.first_shape; sa < held_body.first_shape + held_body.num_shapes;
             ++sa)
          for (int sb = other.first_shape; sb < other.first_shape + other.num_shapes; ++sb)
            if (!check(sa, sb)) return false;
      }
    }
    return true;
  }
};

// ==================================================================== public API

CollisionScene::CollisionScene(std::shared_ptr<const RobotModel> robot,
                               std::shared_ptr<const HandModel> hand,
                               const CollisionSceneOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->robot = std::move(robot);
  impl_->hand = std::move(hand);
  impl_->options = options;
  impl_->order_hand();
  impl_->load_robot();
  impl_->rebuild();
}

CollisionScene::~CollisionScene() = default;
CollisionScene::CollisionScene(CollisionScene&&) noexcept = default;
CollisionScene& CollisionScene::operator=(CollisionScene&&) noexcept = default;

const RobotModel* CollisionScene::robot() const { return impl_->robot.get(); }
const HandModel* CollisionScene::hand() const { return impl_->hand.get(); }
const CollisionSceneOptions& CollisionScene::options() const { return impl_->options; }
void CollisionScene::set_options(const CollisionSceneOptions& options) { impl_->options = options; }

std::string CollisionScene::hand_name(Arm arm) {
  return arm == Arm::Right ? "right_hand" : "left_hand";
}

void CollisionScene::set_table(double top_height, const Eigen::Vector2d& size,
                               const Eigen::Vector2d& center, double thickness) {
  if (!std::isfinite(top_height) || !center.allFinite())
    throw InputError("table height and center must be finite (m)");
  if (!size.allFinite() || (size.array() <= 0.0).any() || !std::isfinite(thickness) ||
      thickness <= 0.0) {
    std::ostringstream msg;
    msg << "table size (" << size.x() << ", " << size.y() << ") and thickness " << thickness
        << " must be positive lengths in m";
    throw InputError(msg.str());
  }
  impl_->has_table = true;
  impl_->table_size = Eigen::Vector3d(size.x(), size.y(), thickness);
  impl_->T_world_table = Eigen::Isometry3d::Identity();
  impl_->T_world_table.translation() =
      Eigen::Vector3d(center.x(), center.y(), top_height - 0.5 * thickness);
  impl_->rebuild();
}

void CollisionScene::remove_table() {
  impl_->has_table = false;
  for (auto it = impl_->user_allowed.begin(); it != impl_->user_allowed.end();)
    it = (it->first == "table" || it->second == "table") ? impl_->user_allowed.erase(it)
                                                         : std::next(it);
  impl_->rebuild();
}

void CollisionScene::add_object(const std::string& name, const TriangleMesh& mesh,
                                const Eigen::Isometry3d& T_world_obj) {
  if (name.empty()) throw InputError("object name must not be empty");
  if (impl_->body_index.count(name) || name == "table" || name == "right_hand" ||
      name == "left_hand")
    throw InputError("object name \"" + name + "\" is already used by a scene body");
  require_finite_pose(T_world_obj, "T_world_obj of \"" + name + "\"");
  auto cm = MeshCache::global().get(mesh, "object \"" + name + "\"");
  impl_->objects.push_back({name, std::move(cm), T_world_obj});
  impl_->rebuild();
}

void CollisionScene::set_object_pose(const std::string& name,
                                     const Eigen::Isometry3d& T_world_obj) {
  require_finite_pose(T_world_obj, "T_world_obj of \"" + name + "\"");
  impl_->object(name).T_world_obj = T_world_obj;
  impl_->rebuild();
}

Eigen::Isometry3d CollisionScene::object_pose(const std::string& name) const {
  return impl_->object(name).T_world_obj;
}

void CollisionScene::remove_object(const std::string& name) {
  impl_->object(name);  // throws on unknown names
  auto& objects = impl_->objects;
  objects.erase(std::remove_if(objects.begin(), objects.end(),
                               [&](const Impl::ObjectSource& o) { return o.name == name; }),
                objects.end());
  for (auto it = impl_->user_allowed.begin(); it != impl_->user_allowed.end();)
    it = (it->first == name || it->second == name) ? impl_->user_allowed.erase(it) : std::next(it);
  impl_->rebuild();
}

std::shared_ptr<const CollisionMesh> CollisionScene::object_mesh(const std::string& name) const {
  return impl_->object(name).mesh;
}

void CollisionScene::allow(const std::string& a, const std::string& b) {
  impl_->require_body(a);
  impl_->require_body(b);
  impl_->user_allowed.insert(a < b ? std::make_pair(a, b) : std::make_pair(b, a));
  impl_->rebuild();
}

bool CollisionScene::allowed(const std::string& a, const std::string& b) const {
  return impl_->is_allowed(impl_->require_body(a), impl_->require_body(b));
}

std::vector<std::string> CollisionScene::body_names() const {
  std::vector<std::string> out;
  for (const auto& b : impl_->bodies) out.push_back(b.name);
  return out;
}

std::vector<std::pair<std::string, std::string>> CollisionScene::mesh_warnings() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& src : impl_->link_sources)
    for (const auto& w : src.warnings)
      out.emplace_back(impl_->robot->links()[static_cast<std::size_t>(src.link)].name, w);
  if (impl_->hand)
    for (std::size_t i = 0; i < impl_->hand->size(); ++i) {
      const auto& d = impl_->hand->piece_mesh(i)->diagnostics();
      if (!d.clean()) out.emplace_back("hand piece " + impl_->hand->piece(i).name, d.summary());
    }
  return out;
}

namespace {
/// 1 per contact record that hit, else 0 (the boolean queries over the contact ones).
template <typename Contact>
std::vector<std::uint8_t> hit_flags(const std::vector<Contact>& hits) {
  std::vector<std::uint8_t> out(hits.size(), 0);
  for (std::size_t i = 0; i < hits.size(); ++i) out[i] = hits[i].hit ? 1 : 0;
  return out;
}
}  // namespace

std::vector<std::uint8_t> CollisionScene::check_hand(
    Arm arm, double jaw_width, const std::vector<Eigen::Isometry3d>& T_world_tcp,
    const std::vector<std::string>& against, const std::optional<HeldPart>& held,
    int workers) const {
  return hit_flags(hand_contacts(arm, jaw_width, T_world_tcp, against, held, workers));
}

std::vector<HandContact> CollisionScene::hand_contacts(
    Arm arm, double jaw_width, const std::vector<Eigen::Isometry3d>& T_world_tcp,
    const std::vector<std::string>& against, const std::optional<HeldPart>& held,
    int workers) const {
  const Impl& m = *impl_;
  if (!m.hand) throw InputError("this collision scene has no hand model");
  m.hand->check_width(jaw_width);
  std::vector<int> targets;
  for (const auto& name : against) {
    const int b = m.require_body(name);
    if (!m.bodies[static_cast<std::size_t>(b)].is_static())
      throw InputError("check_hand: \"" + name +
                       "\" is not a static body; `against` takes \"table\" and object names");
    targets.push_back(b);
  }
  // Cheap primitive first (the table), then parts.
  std::stable_sort(targets.begin(), targets.end(), [&](int a, int b) {
    return m.bodies[static_cast<std::size_t>(a)].kind == BodyKind::Table &&
           m.bodies[static_cast<std::size_t>(b)].kind != BodyKind::Table;
  });
  const std::size_t np = m.hand->size();
  std::vector<Shape> pieces;
  std::vector<Eigen::Isometry3d> T_tcp_piece;
  for (std::size_t i = 0; i < np; ++i) {
    const std::size_t k = m.hand_order[i];
    pieces.push_back(mesh_shape(m.hand->piece_mesh(k)));
    T_tcp_piece.push_back(m.hand->piece_pose(k, jaw_width));
  }
  int held_body = -1;
  if (held) {
    held_body = m.require_object_body(held->object);
    require_finite_pose(held->T_tcp_obj, "T_tcp_obj");
  }
  const int hand_b = m.hand_body[arm_index(arm)];
  for (std::size_t i = 0; i < T_world_tcp.size(); ++i)
    require_finite_pose(T_world_tcp[i], "T_world_tcp[" + std::to_string(i) + "]");
  // Moving shapes: the pieces, then the held part's shapes, with their T_tcp_shape.
  std::vector<const Shape*> moving;
  std::vector<Eigen::Isometry3d> T_tcp_shape;
  std::vector<char> is_piece;
  for (std::size_t p = 0; p < np; ++p) {
    moving.push_back(&pieces[p]);
    T_tcp_shape.push_back(T_tcp_piece[p]);
    is_piece.push_back(1);
  }
  if (held_body >= 0) {
    const Body& hb = m.bodies[static_cast<std::size_t>(held_body)];
    for (int hs = hb.first_shape; hs < hb.first_shape + hb.num_shapes; ++hs) {
      moving.push_back(&m.shapes[static_cast<std::size_t>(hs)]);
      T_tcp_shape.push_back(held->T_tcp_obj * m.shapes[static_cast<std::size_t>(hs)].T_body_shape);
      is_piece.push_back(0);
    }
  }
  // Target shapes with their world poses and centres, and which moving shapes they face.
  struct Target {
    const Shape* shape;
    Eigen::Isometry3d T;
    Eigen::Vector3d center;
    bool vs_hand, vs_held;
    int body;
  };
  std::vector<Target> target_shapes;
  for (int t : targets) {
    if (t == held_body) continue;
    const Body& tb = m.bodies[static_cast<std::size_t>(t)];
    const bool vs_hand = !(hand_b >= 0 && m.is_allowed(hand_b, t));
    const bool vs_held = held_body >= 0 && !m.is_allowed(held_body, t);
    for (int ts = tb.first_shape; ts < tb.first_shape + tb.num_shapes; ++ts) {
      const auto k = static_cast<std::size_t>(ts);
      target_shapes.push_back({&m.shapes[k], m.static_pose[k],
                               m.static_pose[k] * m.shapes[k].center, vs_hand, vs_held, t});
    }
  }
  std::vector<HandContact> out(T_world_tcp.size());
  parallel_for(static_cast<int>(T_world_tcp.size()), workers, [&](int i) {
    thread_local std::vector<Eigen::Isometry3d> pose;
    thread_local std::vector<Eigen::Vector3d> center;
    const Eigen::Isometry3d& T = T_world_tcp[static_cast<std::size_t>(i)];
    pose.resize(moving.size());
    center.resize(moving.size());
    for (std::size_t k = 0; k < moving.size(); ++k) {
      pose[k] = T * T_tcp_shape[k];
      center[k] = pose[k] * moving[k]->center;
    }
    for (const Target& t : target_shapes)
      for (std::size_t k = 0; k < moving.size(); ++k) {
        if (!(is_piece[k] ? t.vs_hand : t.vs_held)) continue;
        if (m.collide(*moving[k], pose[k], center[k], *t.shape, t.T, t.center)) {
          HandContact& c = out[static_cast<std::size_t>(i)];
          c.hit = true;
          c.piece = k < np ? static_cast<int>(m.hand_order[k]) : -1;
          c.body = m.bodies[static_cast<std::size_t>(t.body)].name;
          return;
        }
      }
  });
  return out;
}

std::vector<std::uint8_t> CollisionScene::check_hand_pairs(
    double jaw_width_right, const std::vector<Eigen::Isometry3d>& T_right, double jaw_width_left,
    const std::vector<Eigen::Isometry3d>& T_left, const HeldParts& held, int workers) const {
  return hit_flags(
      hand_pair_contacts(jaw_width_right, T_right, jaw_width_left, T_left, held, workers));
}

std::vector<HandPairContact> CollisionScene::hand_pair_contacts(
    double jaw_width_right, const std::vector<Eigen::Isometry3d>& T_right, double jaw_width_left,
    const std::vector<Eigen::Isometry3d>& T_left, const HeldParts& held, int workers) const {
  const Impl& m = *impl_;
  if (!m.hand) throw InputError("this collision scene has no hand model");
  m.hand->check_width(jaw_width_right, "jaw_width_right");
  m.hand->check_width(jaw_width_left, "jaw_width_left");
  if (T_right.size() != T_left.size())
    throw InputError("check_hand_pairs: T_right has " + std::to_string(T_right.size()) +
                     " poses but T_left has " + std::to_string(T_left.size()) +
                     "; pose i of one hand is paired with pose i of the other");
  // Each side: list of (shape, T_tcp_shape).
  std::array<std::vector<std::pair<Shape, Eigen::Isometry3d>>, 2> side;
  const double widths[2] = {jaw_width_right, jaw_width_left};
  for (int a = 0; a < 2; ++a) {
    for (std::size_t i = 0; i < m.hand->size(); ++i)
      side[a].emplace_back(mesh_shape(m.hand->piece_mesh(i)), m.hand->piece_pose(i, widths[a]));
    if (const auto& part = held.part[static_cast<std::size_t>(a)]) {
      const int ob = m.require_object_body(part->object);
      const Body& b = m.bodies[static_cast<std::size_t>(ob)];
      for (int s = b.first_shape; s < b.first_shape + b.num_shapes; ++s)
        side[a].emplace_back(m.shapes[static_cast<std::size_t>(s)],
                             part->T_tcp_obj * m.shapes[static_cast<std::size_t>(s)].T_body_shape);
    }
  }
  const int np = static_cast<int>(m.hand->size());
  std::vector<HandPairContact> out(T_right.size());
  parallel_for(static_cast<int>(T_right.size()), workers, [&](int i) {
    const auto& Tr = T_right[static_cast<std::size_t>(i)];
    const auto& Tl = T_left[static_cast<std::size_t>(i)];
    for (std::size_t r = 0; r < side[0].size(); ++r)
      for (std::size_t l = 0; l < side[1].size(); ++l)
        if (m.collide(side[0][r].first, Tr * side[0][r].second, side[1][l].first,
                      Tl * side[1][l].second)) {
          HandPairContact& c = out[static_cast<std::size_t>(i)];
          c.hit = true;
          c.piece = {static_cast<int>(r) < np ? static_cast<int>(r) : -1,
                     static_cast<int>(l) < np ? static_cast<int>(l) : -1};
          return;
        }
  });
  return out;
}

bool CollisionScene::is_valid(const Vector12& q12, const HeldParts& held) const {
  thread_local Impl::Scratch scratch;
  const Impl::Posed posed = impl_->pose_state(q12, held, scratch);
  return impl_->for_each_state_pair(posed, scratch, true, [](int, int) { return false; });
}

std::vector<std::uint8_t> CollisionScene::is_valid_batch(const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                                         const HeldParts& held, int workers) const {
  if (Q.cols() != kDualDof)
    throw InputError("Q has " + std::to_string(Q.cols()) + " columns, expected 12 (q12 per row)");
  if (!Q.allFinite()) throw InputError("Q has non-finite entries (NaN or inf)");
  // Validate names and widths once, outside the workers.
  if (Q.rows() > 0) is_valid(Q.row(0).transpose(), held);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(Q.rows()), 0);
  parallel_for(static_cast<int>(Q.rows()), workers, [&](int i) {
    out[static_cast<std::size_t>(i)] = is_valid(Q.row(i).transpose(), held) ? 1 : 0;
  });
  return out;
}

std::vector<std::pair<std::string, std::string>> CollisionScene::colliding_pairs(
    const Vector12& q12, const HeldParts& held) const {
  Impl::Scratch scratch;
  const Impl::Posed posed = impl_->pose_state(q12, held, scratch);
  std::vector<std::pair<std::string, std::string>> out;
  std::set<std::uint64_t> seen;
  impl_->for_each_state_pair(posed, scratch, true, [&](int sa, int sb) {
    const int a = impl_->shapes[static_cast<std::size_t>(sa)].body;
    const int b = impl_->shapes[static_cast<std::size_t>(sb)].body;
    if (seen.insert(pair_key(a, b)).second)
      out.emplace_back(impl_->bodies[static_cast<std::size_t>(a)].name,
                       impl_->bodies[static_cast<std::size_t>(b)].name);
    return true;
  });
  return out;
}

std::vector<std::vector<std::pair<std::string, std::string>>> CollisionScene::colliding_pairs_batch(
    const Eigen::Ref<const Eigen::MatrixXd>& Q, const std::vector<HeldParts>& held,
    int workers) const {
  if (Q.cols() != kDualDof)
    throw InputError("Q has " + std::to_string(Q.cols()) + " columns, expected 12 (q12 per row)");
  if (!Q.allFinite()) throw InputError("Q has non-finite entries (NaN or inf)");
  const auto n = static_cast<std::size_t>(Q.rows());
  if (held.size() != n && held.size() != 1)
    throw InputError("held has " + std::to_string(held.size()) + " entries for " +
                     std::to_string(n) + " states: expected one per state (or one for all)");
  const auto held_at = [&](std::size_t i) -> const HeldParts& {
    return held.size() == 1 ? held[0] : held[i];
  };
  // A bad name or width in held[i] throws in its worker; parallel_for rethrows it here.
  std::vector<std::vector<std::pair<std::string, std::string>>> out(n);
  parallel_for(static_cast<int>(n), workers, [&](int i) {
    const auto k = static_cast<std::size_t>(i);
    out[k] = colliding_pairs(Q.row(i).transpose(), held_at(k));
  });
  return out;
}

Clearance CollisionScene::min_distance(const Vector12& q12, const HeldParts& held) const {
  Impl::Scratch scratch;
  const Impl::Posed posed = impl_->pose_state(q12, held, scratch);
  Clearance best;
  impl_->for_each_state_pair(posed, scratch, false, [&](int sa, int sb) {
    const auto ia = static_cast<std::size_t>(sa), ib = static_cast<std::size_t>(sb);
    const double d = impl_->distance(impl_->shapes[ia], scratch.pose[ia], impl_->shapes[ib],
                                     scratch.pose[ib], best.distance);
    if (d < best.distance) {
      best.distance = d;
      best.a = impl_->bodies[static_cast<std::size_t>(impl_->shapes[ia].body)].name;
      best.b = impl_->bodies[static_cast<std::size_t>(impl_->shapes[ib].body)].name;
    }
    return true;
  });
  return best;
}

bool CollisionScene::hands_clear(const Vector12& q12, const HeldParts& held,
                                 double clearance) const {
  if (!(clearance > 0)) return true;
  thread_local Impl::Scratch scratch;
  const Impl::Posed posed = impl_->pose_state(q12, held, scratch);
  const auto is_held = [&](int body) {
    return body == posed.held_body[0] || body == posed.held_body[1];
  };
  const auto guarded = [&](int body) {
    return impl_->bodies[static_cast<std::size_t>(body)].kind == BodyKind::Hand || is_held(body);
  };
  const auto free_object = [&](int body) {
    return impl_->bodies[static_cast<std::size_t>(body)].kind == BodyKind::Object && !is_held(body);
  };
  return impl_->for_each_state_pair(posed, scratch, false, [&](int sa, int sb) {
    const auto ia = static_cast<std::size_t>(sa), ib = static_cast<std::size_t>(sb);
    const int a = impl_->shapes[ia].body, b = impl_->shapes[ib].body;
    if (!((guarded(a) && free_object(b)) || (guarded(b) && free_object(a)))) return true;
    return !impl_->within(impl_->shapes[ia], scratch.pose[ia], scratch.center[ia],
                          impl_->shapes[ib], scratch.pose[ib], scratch.center[ib], clearance);
  });
}

}  // namespace dualasm
