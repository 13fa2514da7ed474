#include <pybind11/stl.h>

#include "bind_mesh.h"
#include "convert.h"
#include "dualasm/collision/hand_model.h"
#include "dualasm/io/hand_json.h"

namespace dualasm::bindings {

void bind_hand(py::module_& m) {
  py::class_<HandPiece>(m, "HandPiece",
                        "One rigid piece of a hand, in the TCP frame with the jaw closed.")
      .def_readonly("name", &HandPiece::name, "The piece's name (distinct within a hand).")
      .def_readonly("mesh", &HandPiece::mesh, "TriangleMesh in the TCP frame, m.")
      .def_readonly("moves", &HandPiece::moves,
                    "0: fixed; +1 / -1: translated by +-width/2 along y with the jaw.")
      .def_readonly("rotate_z_180", &HandPiece::rotate_z_180,
                    "Turned 180 deg about z before the translation.")
      .def_readonly("mesh_path", &HandPiece::mesh_path, "The mesh file read (\"\" if none).")
      .def("__repr__", [](const HandPiece& p) {
        return "HandPiece('" + p.name + "', moves=" + std::to_string(p.moves) + ")";
      });

  py::class_<HandDescription>(
      m, "HandDescription",
      "What a hand.json describes, validated (read_hand_json): jaw range and pad size in m, the\n"
      "pieces with their meshes loaded (no collision model is built).")
      .def_readonly("name", &HandDescription::name, "The hand's name.")
      .def_readonly("max_width", &HandDescription::max_width, "Largest jaw opening, m.")
      .def_readonly("min_width", &HandDescription::min_width, "Smallest jaw opening, m.")
      .def_readonly("pad_length", &HandDescription::pad_length, "Pad size along TCP z, m.")
      .def_readonly("pad_width", &HandDescription::pad_width, "Pad size along TCP x, m.")
      .def_readonly("pieces", &HandDescription::pieces, "The pieces (>= 1, distinct names).")
      .def_readonly("source", &HandDescription::source, "The file read.")
      .def_readonly("json", &HandDescription::json, "The whole file as compact JSON text.")
      .def_property_readonly(
          "info",
          [](const HandDescription& d) {
            return py::module_::import("json").attr("loads")(d.json);
          },
          "Every field of the file, as a dict (other fields than the ones read are "
          "informational).");

  m.def("read_hand_json", &read_hand_json, py::arg("path"),
        "Read a hand.json and the piece meshes it names (each distinct mesh once, in m).\n"
        "Raises HandError (an InputError) naming the file and the field on bad input, MeshError\n"
        "for a mesh that cannot be loaded.",
        py::call_guard<py::gil_scoped_release>());

  py::class_<HandModel, std::shared_ptr<HandModel>>(
      m, "HandModel",
      "A parallel-jaw hand: rigid pieces in the TCP frame (origin between the fingertip pads,\n"
      "+z approach palm -> fingertips, fingers close along ±y), posed by the jaw width.")
      .def(py::init([](const std::string& name, const py::list& pieces, double max_width) {
             std::vector<HandPiece> out;
             for (const auto& item : pieces) {
               auto t = item.cast<py::tuple>();
               if (t.size() != 4)
                 throw InputError(
                     "hand pieces are (name, mesh, moves, rotate_z_180) tuples, got one of " +
                     std::to_string(t.size()) + " items");
               HandPiece p;
               p.name = t[0].cast<std::string>();
               p.mesh = to_triangle_mesh(t[1], "hand \"" + name + "\" piece \"" + p.name + "\"");
               p.moves = t[2].cast<int>();
               p.rotate_z_180 = t[3].cast<bool>();
               out.push_back(std::move(p));
             }
             return std::make_shared<HandModel>(name, std::move(out), max_width);
           }),
           py::arg("name"), py::arg("pieces"), py::arg("max_width"),
           "pieces: [(name, mesh, moves, rotate_z_180)], each mesh (TriangleMesh or (V, F)) in\n"
           "the TCP frame with the jaw closed; piece pose at jaw width w: Trans(0, moves*w/2, 0)\n"
           "* (RotZ(pi) if rotate_z_180). max_width: the jaw opening in m.")
      .def(py::init([](const HandDescription& d) { return std::make_shared<HandModel>(d); }),
           py::arg("description"), "The collision model of a HandDescription (read_hand_json).")
      .def_property_readonly("name", &HandModel::name)
      .def_property_readonly("max_width", &HandModel::max_width, "Largest jaw width, m.")
      .def_property_readonly(
          "piece_names",
          [](const HandModel& h) {
            std::vector<std::string> names;
            for (std::size_t i = 0; i < h.size(); ++i) names.push_back(h.piece(i).name);
            return names;
          },
          "Names of the pieces, in construction order.")
      .def(
          "piece_mesh", [](const HandModel& h, std::size_t i) { return h.piece(i).mesh; },
          py::arg("index"), "Mesh of piece `index` in the TCP frame, jaw closed.")
      .def(
          "piece_poses",
          [](const HandModel& h, double width) {
            h.check_width(width);
            std::vector<Eigen::Isometry3d> out;
            for (std::size_t i = 0; i < h.size(); ++i) out.push_back(h.piece_pose(i, width));
            return from_poses(out);
          },
          py::arg("jaw_width"), "T_tcp_piece (P, 4, 4) of every piece at jaw_width (m).");
}

}  // namespace dualasm::bindings
