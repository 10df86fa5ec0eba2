// glTF <-> Unity coordinates, the frame VMC carries. glTF is right-handed, +Y up, and a
// character faces +Z (its left hand at +X); Unity is left-handed, +Y up, a character faces +Z
// (its left hand at -X). The conversion is the mirror S = diag(-1, 1, 1), UniGLTF's "reverse X"
// (what UniVRM does for VRM 1.0 files, which face +Z in glTF as ours do):
//   position  (x, y, z)    -> (-x, y, z)
//   rotation  R            -> S R S, i.e. quaternion (x, y, z, w) -> (x, -y, -z, w)
// (a mirror turns a rotation by theta about axis a into one by -theta about S a). The mirror is
// its own inverse, so the same functions convert back. Sides keep their names: glTF +X (the
// character's left) becomes Unity -X (still its left), so LeftUpperArm is the left arm in both.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace posecast::vmc {

inline glm::vec3 MirrorX(const glm::vec3& p) { return glm::vec3(-p.x, p.y, p.z); }
// GLM quaternions are constructed (w, x, y, z).
inline glm::quat MirrorX(const glm::quat& q) { return glm::quat(q.w, q.x, -q.y, -q.z); }

inline glm::vec3 GltfToUnity(const glm::vec3& p) { return MirrorX(p); }
inline glm::quat GltfToUnity(const glm::quat& q) { return MirrorX(q); }
inline glm::vec3 UnityToGltf(const glm::vec3& p) { return MirrorX(p); }
inline glm::quat UnityToGltf(const glm::quat& q) { return MirrorX(q); }

}  // namespace posecast::vmc
