#include <cstring>
#include <vector>

#include "bind_mesh.h"
#include "convert.h"
#include "dualasm/render/rasterizer.h"

namespace dualasm::bindings {

namespace {

Eigen::Vector3d to_vec3(const py::handle& h, const std::string& what) {
  Array a = Array::ensure(h);
  if (!a) throw InputError(what + " must be 3 numbers");
  if (a.ndim() != 1 || a.shape(0) != 3)
    throw InputError(what + " has shape " + shape_of(a) + ", expected (3,)");
  return Eigen::Map<const Eigen::Vector3d>(a.data());
}

py::array_t<std::uint8_t> to_numpy(const RasterImage& image) {
  const std::vector<py::ssize_t> shape = {image.height, image.width, 3};
  py::array_t<std::uint8_t> out(shape);
  std::memcpy(out.mutable_data(), image.rgb.data(), image.rgb.size());
  return out;
}

}  // namespace

void bind_rasterizer(py::module_& m) {
  const RasterStyle d;
  py::class_<Rasterizer>(
      m, "Rasterizer",
      "A CPU z-buffer rasterizer: meshes are added once, then drawn at any poses and camera\n"
      "to an RGB image. Flat Lambert shading (ambient + a key light that moves with the\n"
      "camera + a fill light fixed in the world), both sides of every face drawn, darker\n"
      "silhouette and crease lines, antialiasing by supersampling. No GL, no display.")
      .def(py::init([](const py::handle& background, double ambient, const py::handle& key,
                       double key_intensity, const py::handle& fill, double fill_intensity,
                       double gamma, double edge_darkening, double crease_degrees) {
             RasterStyle s;
             s.background = to_vec3(background, "background");
             s.ambient = ambient;
             s.key_direction_camera = to_vec3(key, "key_direction_camera");
             s.key_intensity = key_intensity;
             s.fill_direction_world = to_vec3(fill, "fill_direction_world");
             s.fill_intensity = fill_intensity;
             s.gamma = gamma;
             s.edge_darkening = edge_darkening;
             s.crease_degrees = crease_degrees;
             return std::make_unique<Rasterizer>(s);
           }),
           py::kw_only(), py::arg("background") = d.background, py::arg("ambient") = d.ambient,
           py::arg("key_direction_camera") = d.key_direction_camera,
           py::arg("key_intensity") = d.key_intensity,
           py::arg("fill_direction_world") = d.fill_direction_world,
           py::arg("fill_intensity") = d.fill_intensity, py::arg("gamma") = d.gamma,
           py::arg("edge_darkening") = d.edge_darkening,
           py::arg("crease_degrees") = d.crease_degrees,
           "background: RGB 0..1 written as it is. A face of colour c with camera-facing normal\n"
           "n is lit c * (ambient + key_intensity * max(0, n.key) + fill_intensity *\n"
           "max(0, n.fill)), clipped to 1, then raised to 1/gamma. key_direction_camera points\n"
           "towards the key light in the camera frame (OpenGL: -z forward, +y up);\n"
           "fill_direction_world towards the fill light in the world. Silhouette and crease\n"
           "(> crease_degrees) samples are darkened by edge_darkening (0..1; 0 = no lines).")
      .def(
          "add_mesh",
          [](Rasterizer& r, const py::handle& mesh, const py::handle& color) {
            const std::string what = "rasterizer mesh " + std::to_string(r.size());
            return r.add_mesh(to_triangle_mesh(mesh, what), to_vec3(color, what + " colour"));
          },
          py::arg("mesh"), py::arg("color"),
          "Add a mesh (TriangleMesh, trimesh-like or (V, F)) in its own frame, m, drawn in\n"
          "color (RGB 0..1). Returns its index: render() takes one pose per mesh, in order.")
      .def("__len__", &Rasterizer::size, "Number of meshes added.")
      .def(
          "__repr__",
          [](const Rasterizer& r) { return "Rasterizer(" + std::to_string(r.size()) + " meshes)"; })
      .def(
          "render",
          [](const Rasterizer& r, const py::handle& poses, const py::handle& T_world_camera,
             double yfov, int width, int height, int supersampling, double znear, double zfar) {
            std::vector<Eigen::Isometry3d> T = to_poses(poses, "poses");
            if (T.size() != r.size())
              throw InputError("poses: " + std::to_string(T.size()) + " poses for " +
                               std::to_string(r.size()) +
                               " meshes; give an (N, 4, 4) stack, one T_world_mesh per mesh");
            RasterCamera camera{to_pose(T_world_camera, "T_world_camera"), yfov, znear, zfar};
            RasterImage image;
            {
              py::gil_scoped_release release;
              image = r.render(T, camera, width, height, supersampling);
            }
            return to_numpy(image);
          },
          py::arg("poses"), py::arg("T_world_camera"), py::arg("yfov"), py::arg("width"),
          py::arg("height"), py::arg("supersampling") = 2, py::arg("znear") = 0.05,
          py::arg("zfar") = 20.0,
          "Draw every mesh at poses (N, 4, 4) T_world_mesh seen from T_world_camera (4, 4;\n"
          "OpenGL convention: the camera looks along its -z, +y up) with vertical field of\n"
          "view yfov (rad) into an RGB uint8 array (height, width, 3), row 0 at the top.\n"
          "supersampling (1..4) samples per pixel side are box-filtered (antialiasing).\n"
          "Geometry nearer than znear is clipped, farther than zfar (m) not drawn. Raises\n"
          "InputError on sizes outside 1..8192 or a pose count that is not len(self).");
}

}  // namespace dualasm::bindings
