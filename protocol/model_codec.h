// The model matrix of a compact block (PROTOCOL.md §7.4 item 1): 12 floats, exact. Against a
// baseline it is coded as "unchanged", or as the residuals of its floats' ordered integer keys
// from the joints' prediction (a travelling character: a few bits), or as 12 raw floats.
#pragma once

#include <cstdint>

#include "protocol/compact_coding.h"
#include "protocol/wire.h"

namespace posecast::protocol {

// The ordered integer key of a float's bits, a bijection between the 2^32 bit patterns and
// int32: bits for a sign bit 0, else -1 - (bits & 0x7FFFFFFF). Keys order like the floats (-0.0
// is -1, just below +0.0 at 0); NaNs and infinities lie beyond ±0x7F800000.
int32_t ModelKey(float f);
float ModelFloatFromKey(int32_t key);

// Writes the model field: when `a` is null (a keyframe) 12 raw floats, else 1 bit changed and,
// when changed, 1 bit predicted and either four groups of three key residuals (prediction from a
// and, when not null, b) or 12 raw floats, whichever is shorter. Arrays are 12 floats.
bool WriteModel(BitWriter& w, const float current[12], const float* a, const float* b,
                const compact::PredictionAges& ages);

// Reads what WriteModel wrote into out (12 floats; it must not alias a or b). Refuses a key
// outside int32 (kOutOfRange), one that is NaN or infinite (kNotFinite), a group code above 33
// (kOutOfRange) and a changed model bitwise equal to a's (kOutOfRange), through r.Fail.
bool ReadModel(BitReader& r, const float* a, const float* b, const compact::PredictionAges& ages,
               float out[12]);

}  // namespace posecast::protocol
