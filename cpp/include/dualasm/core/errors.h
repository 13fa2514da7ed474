#pragma once
// Typed errors for bad input. Each maps to a Python ValueError subclass of the same name.
#include <stdexcept>
#include <string>

namespace dualasm {

/// Bad input: a wrong size, a non-finite number, an unknown name, a missing file.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A URDF that cannot be read or does not describe a usable dual-arm robot.
class UrdfError : public InputError {
 public:
  using InputError::InputError;
};

/// A mesh that cannot be loaded or is not a usable triangle mesh.
class MeshError : public InputError {
 public:
  using InputError::InputError;
};

/// A hand description (hand.json) that cannot be read or does not describe a usable hand.
class HandError : public InputError {
 public:
  using InputError::InputError;
};

/// An SRDF that cannot be read or does not fit its robot (a UrdfError: it describes the robot).
class SrdfError : public UrdfError {
 public:
  using UrdfError::UrdfError;
};

}  // namespace dualasm
