#pragma once
// The planner's StateValidator answered by the collision scene: the full-state check with the
// held parts attached, optionally with extra pairs allowed for one motion (contacts that are
// intended there: a part leaving the table at the lift, the parts mating at the insertion).
#include <string>
#include <utility>
#include <vector>

#include "dualasm/collision/collision_scene.h"
#include "dualasm/planning/state_validator.h"

namespace dualasm {

class SceneValidator : public StateValidator {
 public:
  /// Keeps a reference: `scene` must outlive the validator and must not be set up (add_object,
  /// allow, ...) while it is in use. `allowed`: body pairs ignored for this validator only.
  explicit SceneValidator(const CollisionScene& scene, HeldParts held = {},
                          std::vector<CollisionPair> allowed = {});

  /// CollisionScene::is_valid(q, held); with `allowed` pairs: no colliding pair outside them.
  bool is_valid(const Vector12& q) const override;
  /// CollisionScene::colliding_pairs(q, held) without the allowed pairs.
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override;

  const CollisionScene& scene() const { return scene_; }
  const HeldParts& held() const { return held_; }
  const std::vector<CollisionPair>& allowed() const { return allowed_; }

 private:
  bool is_allowed(const CollisionPair& p) const;
  const CollisionScene& scene_;
  HeldParts held_;
  std::vector<CollisionPair> allowed_;
};

/// A SceneValidator that also keeps the hands and held parts `clearance` m from the objects
/// they do not hold (CollisionScene::hands_clear). Discrete checks step over a collision
/// thinner than their spacing; a free-space plan kept that far off the parts lets its checked
/// states stand for the motion between them.
class ClearanceValidator : public StateValidator {
 public:
  /// Keeps a reference: `inner` must outlive this validator. Throws InputError unless
  /// clearance ≥ 0 m and finite.
  ClearanceValidator(const SceneValidator& inner, double clearance);

  bool is_valid(const Vector12& q) const override;
  /// The inner validator's colliding pairs; a state that only comes too close names none.
  std::vector<CollisionPair> describe_collision(const Vector12& q) const override;
  double clearance() const { return clearance_; }

 private:
  const SceneValidator& inner_;
  double clearance_;
};

}  // namespace dualasm
