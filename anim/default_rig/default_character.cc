#include "anim/default_rig/default_character.h"

#include "anim/default_rig/glb_writer.h"
#include "anim/default_rig/raw_character.h"

namespace posecast::default_rig {

const RawCharacter& DefaultRawCharacter() {
  static const RawCharacter character = [] {
    RawCharacter c;
    BuildRig(c);
    BuildClips(c);
    return c;
  }();
  return character;
}

const std::vector<uint8_t>& DefaultCharacterGlb() {
  static const std::vector<uint8_t> glb = WriteGlb(DefaultRawCharacter());
  return glb;
}

}  // namespace posecast::default_rig
