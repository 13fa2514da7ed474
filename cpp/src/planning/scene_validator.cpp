#include "dualasm/planning/scene_validator.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "dualasm/core/errors.h"

namespace dualasm {

SceneValidator::SceneValidator(const CollisionScene& scene, HeldParts held,
                               std::vector<CollisionPair> allowed)
    : scene_(scene), held_(std::move(held)), allowed_(std::move(allowed)) {
  const auto names = scene.body_names();
  for (const auto& [a, b] : allowed_) {
    for (const auto& n : {a, b}) {
      if (std::find(names.begin(), names.end(), n) == names.end())
        throw InputError("allowed pair names an unknown body \"" + n + "\"");
    }
  }
}

bool SceneValidator::is_allowed(const CollisionPair& p) const {
  return std::any_of(allowed_.begin(), allowed_.end(), [&](const CollisionPair& a) {
    return (a.first == p.first && a.second == p.second) ||
           (a.first == p.second && a.second == p.first);
  });
}

bool SceneValidator::is_valid(const Vector12& q) const {
  if (allowed_.empty()) return scene_.is_valid(q, held_);
  if (scene_.is_valid(q, held_)) return true;
  for (const auto& p : scene_.colliding_pairs(q, held_))
    if (!is_allowed(p)) return false;
  return true;
}

std::vector<CollisionPair> SceneValidator::describe_collision(const Vector12& q) const {
  std::vector<CollisionPair> out;
  for (auto& p : scene_.colliding_pairs(q, held_))
    if (!is_allowed(p)) out.push_back(std::move(p));
  return out;
}

ClearanceValidator::ClearanceValidator(const SceneValidator& inner, double clearance)
    : inner_(inner), clearance_(clearance) {
  if (!(clearance >= 0) || !std::isfinite(clearance))
    throw InputError("clearance must be a finite distance >= 0 m, got " +
                     std::to_string(clearance));
}

bool ClearanceValidator::is_valid(const Vector12& q) const {
  return inner_.is_valid(q) && inner_.scene().hands_clear(q, inner_.held(), clearance_);
}

std::vector<CollisionPair> ClearanceValidator::describe_collision(const Vector12& q) const {
  return inner_.describe_collision(q);
}

}  // namespace dualasm
