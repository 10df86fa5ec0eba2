// The quantiser's structure-of-arrays kernel: one step quantises up to lanes::kLanes
// (entity, joint) pairs, one per SIMD lane. Included by protocol/quantize.cc once per instruction
// set, inside a namespace that provides `lanes` (simd_lanes_*.inc) and the shared scalar parts
// (Pair, JobLanes, StepContext, SlowJoint, kIdentity); see there for the design and exactness.

using lanes::F;
using lanes::I;
using lanes::kLanes;
using lanes::M;

// Affine 3x4 matrices by lanes: m[row][column], column 3 the translation.
struct Mat {
  F m[3][4];
};

// Lane l from base[l], a column-major glm::mat4 (its bottom row is not read).
void Gather(const float* const base[kLanes], Mat& out) {
  for (int c = 0; c < 4; ++c) {
    F col[4];
    lanes::GatherColumns(base, 4 * c, col);
    out.m[0][c] = col[0], out.m[1][c] = col[1], out.m[2][c] = col[2];
  }
}

// Lane l into base[l], bottom row (0, 0, 0, 1).
void Scatter(const Mat& x, float* const base[kLanes]) {
  for (int c = 0; c < 4; ++c) {
    const F col[4] = {x.m[0][c], x.m[1][c], x.m[2][c], lanes::Set(c == 3 ? 1.0f : 0.0f)};
    lanes::ScatterColumns(col, base, 4 * c);
  }
}

// out = a * b for affine a and b, per lane glm's sums in glm's order,
// ((a_r0 b_0c + a_r1 b_1c) + a_r2 b_2c) (+ a_r3 for the translation). glm also adds a_r3 * 0 to
// the linear columns, which can only turn a -0 into +0: the values are the same.
void Product(const Mat& a, const Mat& b, Mat& out) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      out.m[r][c] = a.m[r][0] * b.m[0][c] + a.m[r][1] * b.m[1][c] + a.m[r][2] * b.m[2][c];
    }
    out.m[r][3] = out.m[r][3] + a.m[r][3];
  }
}

// Inverse of an affine matrix from its adjugate; non-finite lanes where singular. Encoder only:
// it steers the decomposition, the bound is checked on the rebuilt joint.
void Inverse(const Mat& a, Mat& inv) {
  const F(&m)[3][4] = a.m;
  inv.m[0][0] = m[1][1] * m[2][2] - m[2][1] * m[1][2];
  inv.m[0][1] = m[2][1] * m[0][2] - m[0][1] * m[2][2];
  inv.m[0][2] = m[0][1] * m[1][2] - m[1][1] * m[0][2];
  inv.m[1][0] = m[2][0] * m[1][2] - m[1][0] * m[2][2];
  inv.m[1][1] = m[0][0] * m[2][2] - m[2][0] * m[0][2];
  inv.m[1][2] = m[1][0] * m[0][2] - m[0][0] * m[1][2];
  inv.m[2][0] = m[1][0] * m[2][1] - m[2][0] * m[1][1];
  inv.m[2][1] = m[2][0] * m[0][1] - m[0][0] * m[2][1];
  inv.m[2][2] = m[0][0] * m[1][1] - m[1][0] * m[0][1];
  const F inv_det =
      lanes::Set(1.0f) / (m[0][0] * inv.m[0][0] + m[1][0] * inv.m[0][1] + m[2][0] * inv.m[0][2]);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) inv.m[r][c] = inv.m[r][c] * inv_det;
  }
  for (int r = 0; r < 3; ++r) {
    inv.m[r][3] =
        lanes::Zero() - (inv.m[r][0] * m[0][3] + inv.m[r][1] * m[1][3] + inv.m[r][2] * m[2][3]);
  }
}

bool AllWithin(F value, float limit) {
  return lanes::Bits(lanes::LessEq(lanes::Abs(value), lanes::Set(limit))) == (1 << kLanes) - 1;
}

// Translation error |t(x) - t(target)| per lane.
F TranslationError(const Mat& x, const Mat& target) {
  const F d0 = x.m[0][3] - target.m[0][3], d1 = x.m[1][3] - target.m[1][3],
          d2 = x.m[2][3] - target.m[2][3];
  return lanes::Sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

// Frobenius norm of the 3x3 difference per lane.
F LinearError(const Mat& x, const Mat& target) {
  F sq = lanes::Zero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const F d = x.m[r][c] - target.m[r][c];
      sq = sq + d * d;
    }
  }
  return lanes::Sqrt(sq);
}

// Which lanes of `check` meet the bound |dT| + sigma_max(dA) * lever <= tolerance, decided
// exactly as the scalar path's exact check (SpectralNorm) would. sigma_max^2 is the largest
// eigenvalue of B = dA^T dA: Gershgorin bounds it from above, the Rayleigh quotient of B's largest
// column from below (both exact for a pure rotation error); only lanes between the two, rare, pay
// for the exact norm.
M ExactPass(const Mat& x, const Mat& target, F translation_error, F lever, float tolerance,
            M check) {
  F d[3][3];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) d[r][c] = x.m[r][c] - target.m[r][c];
  }
  F b[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int k = i; k < 3; ++k) {
      b[i][k] = d[0][i] * d[0][k] + d[1][i] * d[1][k] + d[2][i] * d[2][k];
      b[k][i] = b[i][k];
    }
  }
  F upper = lanes::Zero();
  for (int i = 0; i < 3; ++i) {
    const F row = lanes::Abs(b[i][0]) + lanes::Abs(b[i][1]) + lanes::Abs(b[i][2]);
    upper = lanes::Select(lanes::Greater(row, upper), row, upper);
  }
  const M col1 = lanes::Greater(b[1][1], b[0][0]);
  const M col2 = lanes::Greater(b[2][2], lanes::Select(col1, b[1][1], b[0][0]));
  F v[3], bv[3];
  for (int r = 0; r < 3; ++r) {
    v[r] = lanes::Select(col2, b[r][2], lanes::Select(col1, b[r][1], b[r][0]));
  }
  for (int r = 0; r < 3; ++r) bv[r] = b[r][0] * v[0] + b[r][1] * v[1] + b[r][2] * v[2];
  const F vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
  const F bvbv = bv[0] * bv[0] + bv[1] * bv[1] + bv[2] * bv[2];
  // |Bv| / |v| <= lambda_max; 0 when B is 0 (v = 0: NaN, selected away).
  const F lower =
      lanes::Select(lanes::Greater(vv, lanes::Zero()), lanes::Sqrt(bvbv / vv), lanes::Zero());
  // Margins for the float rounding of B and of the quotients (relative ~1e-6).
  const F high = translation_error + lanes::Sqrt(upper * lanes::Set(1.0f + 1e-5f)) * lever;
  const F low = translation_error + lanes::Sqrt(lower * lanes::Set(1.0f - 1e-5f)) * lever;
  const F tol = lanes::Set(tolerance);
  M pass = lanes::And(check, lanes::LessEq(high, tol));
  int undecided = lanes::Bits(lanes::AndNot(pass, lanes::And(check, lanes::LessEq(low, tol))));
  if (undecided != 0) {
    alignas(32) float dl[3][3][kLanes], te[kLanes], lv[kLanes];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) std::memcpy(dl[r][c], &d[r][c], sizeof(dl[r][c]));
    }
    std::memcpy(te, &translation_error, sizeof(te));
    std::memcpy(lv, &lever, sizeof(lv));
    int bits = 0;
    while (undecided != 0) {
      const int l = std::countr_zero(static_cast<unsigned>(undecided));
      undecided &= undecided - 1;
      glm::mat3 m;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m[c][r] = dl[r][c][l];
      }
      if (te[l] + SpectralNorm(m) * lv[l] <= tolerance) bits |= 1 << l;
    }
    pass = lanes::Or(pass, lanes::FromBits(bits));
  }
  return pass;
}

// L'_j's linear columns from the rebuilt rotation and scale integers (§7.3 steps 2-3, as
// DequantizeJoint: 1 + s * step, then each column of R times its scale).
void ComposeLinear(const F rot[3][3], const I ints[3], F scale_step, Mat& local) {
  for (int c = 0; c < 3; ++c) {
    const F scale = lanes::Set(1.0f) + lanes::ToFloat(ints[c]) * scale_step;
    for (int r = 0; r < 3; ++r) local.m[r][c] = rot[r][c] * scale;
  }
}

// Quantises pairs[0, count) (lanes past `count` repeat lane 0). Marks ctx.failed[job] for a job
// with a joint that cannot meet the bound.
void QuantizeStep(const StepContext& ctx, const Pair* pairs, int count) {
  const RigCodec& rig = ctx.rig;
  const float *palette[kLanes], *parent_mesh[kLanes];
  float* mesh[kLanes];
  const char* last[kLanes];
  char* out[kLanes];
  // Batches fill a step with one joint of several jobs: the rig's part is the same in every lane.
  const bool uniform = pairs[0].joint == pairs[count - 1].joint;
  if (uniform) {
    const int j = pairs[0].joint;
    const int p = rig.parents[j];
    for (int l = 0; l < kLanes; ++l) {
      const JobLanes& job = ctx.jobs[pairs[l < count ? l : 0].job];
      palette[l] = &job.palette[j][0][0];
      parent_mesh[l] = &job.mesh[p < 0 ? 0 : p][0][0];  // a root's parent is the identity
      mesh[l] = &job.mesh[j][0][0];
      out[l] = reinterpret_cast<char*>(job.out + j);
      last[l] = reinterpret_cast<const char*>(job.last + j);
    }
    if (p < 0) std::fill(parent_mesh, parent_mesh + kLanes, &kIdentity[0][0]);
  } else {
    for (int l = 0; l < kLanes; ++l) {
      const Pair& pair = pairs[l < count ? l : 0];
      const JobLanes& job = ctx.jobs[pair.job];
      const int j = pair.joint;
      const int p = rig.parents[j];
      palette[l] = &job.palette[j][0][0];
      parent_mesh[l] = p >= 0 ? &job.mesh[p][0][0] : &kIdentity[0][0];
      mesh[l] = &job.mesh[j][0][0];
      out[l] = reinterpret_cast<char*>(job.out + j);
      last[l] = reinterpret_cast<const char*>(job.last + j);
    }
  }
  Mat bind_lanes;
  F joint_constants[4];
  if (uniform) {
    const int j = pairs[0].joint;
    const glm::mat4& b = rig.binds[j];
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) bind_lanes.m[r][c] = lanes::Set(b[c][r]);
    }
    for (int k = 0; k < 4; ++k) joint_constants[k] = lanes::Set(ctx.constants[j][k]);
  } else {
    const float *bind[kLanes], *constants[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const int j = pairs[l < count ? l : 0].joint;
      bind[l] = &rig.binds[j][0][0];
      constants[l] = &ctx.constants[j][0];
    }
    Gather(bind, bind_lanes);
    lanes::GatherColumns(constants, 0, joint_constants);
  }
  const F one = lanes::Set(1.0f);
  const F rotation_step = joint_constants[0];
  const F translation_step = joint_constants[1];
  const F scale_step = joint_constants[2];
  const F lever = joint_constants[3];
  const F tolerance = lanes::Set(rig.tolerance);

  Mat target, parent, local;
  {
    Mat p;
    Gather(palette, p);
    Product(p, bind_lanes, target);  // X_j, mesh space
    Gather(parent_mesh, parent);     // X'_parent as rebuilt (identity for a root)
    Mat inverse;
    Inverse(parent, inverse);
    Product(inverse, target, local);  // what L'_j approximates
  }

  // Scale: column norms, s_0 negative for a negative determinant.
  const F(&lm)[3][4] = local.m;
  F scale[3];
  M ok = lanes::FromBits(-1);
  for (int c = 0; c < 3; ++c) {
    scale[c] = lanes::Sqrt(lm[0][c] * lm[0][c] + lm[1][c] * lm[1][c] + lm[2][c] * lm[2][c]);
    ok = lanes::And(ok, lanes::And(lanes::Greater(scale[c], lanes::Set(1e-12f)),
                                   lanes::Less(scale[c], lanes::Set(INFINITY))));
  }
  const F det = lm[0][0] * (lm[1][1] * lm[2][2] - lm[2][1] * lm[1][2]) -
                lm[0][1] * (lm[1][0] * lm[2][2] - lm[2][0] * lm[1][2]) +
                lm[0][2] * (lm[1][0] * lm[2][1] - lm[2][0] * lm[1][1]);
  scale[0] = lanes::Select(lanes::Less(det, lanes::Zero()), lanes::Zero() - scale[0], scale[0]);
  F rot[3][3];  // rotation, m(r, c) = local(r, c) / s_c
  for (int c = 0; c < 3; ++c) {
    const F inv = one / scale[c];
    for (int r = 0; r < 3; ++r) rot[r][c] = lm[r][c] * inv;
  }
  static_assert(offsetof(QuantizedJoint, translation) == 12 &&
                offsetof(QuantizedJoint, scale) == 24 &&
                offsetof(QuantizedJoint, rotation_index) == 36 && sizeof(QuantizedJoint) == 40);
  I last_ints[2][4];  // (t0 t1 t2 s0), (s0 s1 s2 index|padding)
  lanes::GatherInts(last, 12, last_ints[0]);
  lanes::GatherInts(last, 24, last_ints[1]);
  const I preferred = lanes::AndInt(last_ints[1][3], 0xFF);  // 255: no previous pose
  const M has_last = lanes::Not(lanes::EqualInt(preferred, lanes::SetInt(0xFF)));

  // Quaternion from the largest of 4c^2 - 1 (glm::quat_cast's choice, ties to w, x, y, z), or
  // the previous tick's dropped component while it stays >= 0.5 (4c^2 - 1 >= 0): fewer switches.
  // The dropped component is the one the quaternion is taken from, so it is positive (4c^2 >= 1)
  // and v = 4 c * q needs no square root; v is normalised once, with the rounding.
  const F fx = rot[0][0] - rot[1][1] - rot[2][2];
  const F fy = rot[1][1] - rot[0][0] - rot[2][2];
  const F fz = rot[2][2] - rot[0][0] - rot[1][1];
  const F fw = rot[0][0] + rot[1][1] + rot[2][2];
  M is_x, is_y, is_z, is_w;
  {
    const M cx = lanes::Greater(fx, fw);
    const F best_x = lanes::Select(cx, fx, fw);
    const M cy = lanes::Greater(fy, best_x);
    const M cz = lanes::Greater(fz, lanes::Select(cy, fy, best_x));
    const M px = lanes::EqualInt(preferred, lanes::SetInt(0));
    const M py = lanes::EqualInt(preferred, lanes::SetInt(1));
    const M pz = lanes::EqualInt(preferred, lanes::SetInt(2));
    const M pw = lanes::EqualInt(preferred, lanes::SetInt(3));
    const F f_preferred = lanes::Select(px, fx, lanes::Select(py, fy, lanes::Select(pz, fz, fw)));
    const M prefer = lanes::And(lanes::Or(lanes::Or(px, py), lanes::Or(pz, pw)),
                                lanes::GreaterEq(f_preferred, lanes::Zero()));
    is_x = lanes::Select(prefer, px, lanes::AndNot(lanes::Or(cy, cz), cx));
    is_y = lanes::Select(prefer, py, lanes::AndNot(cz, cy));
    is_z = lanes::Select(prefer, pz, cz);
    is_w = lanes::Select(prefer, pw, lanes::Not(lanes::Or(cx, lanes::Or(cy, cz))));
  }
  const F dx = rot[2][1] - rot[1][2], dy = rot[0][2] - rot[2][0], dz = rot[1][0] - rot[0][1];
  const F ayz = rot[2][1] + rot[1][2], axz = rot[0][2] + rot[2][0], axy = rot[1][0] + rot[0][1];
  // The kept components (x y z w without the dropped one, in order) of v, and v's dropped one.
  const F kept[3] = {lanes::Select(is_w, dx, lanes::Select(is_z, axz, axy)),
                     lanes::Select(is_w, dy, lanes::Select(is_x, axz, ayz)),
                     lanes::Select(is_x, dx, lanes::Select(is_y, dy, dz))};
  const F big = lanes::Select(is_x, fx, lanes::Select(is_y, fy, lanes::Select(is_z, fz, fw))) + one;
  const F to_ints =
      one / (lanes::Sqrt(kept[0] * kept[0] + kept[1] * kept[1] + kept[2] * kept[2] + big * big) *
             rotation_step);
  const F per_translation_step = one / translation_step;
  const F per_scale_step = one / scale_step;
  const I index =
      lanes::Select(is_x, lanes::SetInt(0),
                    lanes::Select(is_y, lanes::SetInt(1),
                                  lanes::Select(is_z, lanes::SetInt(2), lanes::SetInt(3))));
  I rot_int[3], tr_int[3], sc_int[3];
  bool in_range = true;
  for (int k = 0; k < 3; ++k) {
    const F r = kept[k] * to_ints;
    const F t = lm[k][3] * per_translation_step;
    const F s = (scale[k] - one) * per_scale_step;
    in_range = in_range && AllWithin(r, static_cast<float>(kMaxRotationInt)) &&
               AllWithin(t, static_cast<float>(kMaxLinearInt)) &&
               AllWithin(s, static_cast<float>(kMaxLinearInt));
    rot_int[k] = lanes::Round(r), tr_int[k] = lanes::Round(t), sc_int[k] = lanes::Round(s);
  }
  if (!in_range) {  // which lanes (never for a pose within the rig's ranges)
    int bits = 0;
    for (int l = 0; l < kLanes; ++l) {
      bool lane_ok = true;
      for (int k = 0; k < 3; ++k) {
        lane_ok = lane_ok && std::fabs(lanes::Lane(kept[k] * to_ints, l)) <= kMaxRotationInt &&
                  std::fabs(lanes::Lane(lm[k][3] * per_translation_step, l)) <= kMaxLinearInt &&
                  std::fabs(lanes::Lane((scale[k] - one) * per_scale_step, l)) <= kMaxLinearInt;
      }
      bits |= lane_ok ? 1 << l : 0;
    }
    ok = lanes::And(ok, lanes::FromBits(bits));
  }

  // Rebuild (§7.3), operation for operation as DequantizeJoint, and X'_j = X'_parent * L'_j.
  F rebuilt_rot[3][3];  // R_j (row, column) as glm::mat3_cast builds it
  {
    const F k0 = lanes::ToFloat(rot_int[0]) * rotation_step;
    const F k1 = lanes::ToFloat(rot_int[1]) * rotation_step;
    const F k2 = lanes::ToFloat(rot_int[2]) * rotation_step;
    const F dropped = lanes::Sqrt(lanes::MaxZero(one - (k0 * k0 + k1 * k1 + k2 * k2)));
    const F c0 = lanes::Select(is_x, dropped, k0);
    const F c1 = lanes::Select(is_x, k0, lanes::Select(is_y, dropped, k1));
    const F c2 = lanes::Select(lanes::Or(is_x, is_y), k1, lanes::Select(is_z, dropped, k2));
    const F c3 = lanes::Select(is_w, dropped, k2);
    const F norm = lanes::Sqrt(c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3);
    const F x = c0 / norm, y = c1 / norm, z = c2 / norm, w = c3 / norm;
    const F xx = x * x, yy = y * y, zz = z * z, xz = x * z, xy = x * y, yz = y * z;
    const F wx = w * x, wy = w * y, wz = w * z;
    const F two = lanes::Set(2.0f);
    rebuilt_rot[0][0] = one - two * (yy + zz);
    rebuilt_rot[1][0] = two * (xy + wz);
    rebuilt_rot[2][0] = two * (xz - wy);
    rebuilt_rot[0][1] = two * (xy - wz);
    rebuilt_rot[1][1] = one - two * (xx + zz);
    rebuilt_rot[2][1] = two * (yz + wx);
    rebuilt_rot[0][2] = two * (xz + wy);
    rebuilt_rot[1][2] = two * (yz - wx);
    rebuilt_rot[2][2] = one - two * (xx + yy);
  }
  Mat rebuilt_local, rebuilt;
  ComposeLinear(rebuilt_rot, sc_int, scale_step, rebuilt_local);
  for (int r = 0; r < 3; ++r) rebuilt_local.m[r][3] = lanes::ToFloat(tr_int[r]) * translation_step;
  Product(parent, rebuilt_local, rebuilt);

  // Joint error bound |dT| + sigma_max(dA) * L_j (§7.6). The Frobenius norm bounds sigma_max
  // from above (cheap, with a margin for its rounding) and, over sqrt(3), from below: between the
  // two only the exact norm decides, on the scalar path.
  const F cheap_factor = lanes::Set(1.0f + 1e-5f) * lever;
  const F low_factor = lanes::Set(0.57735026f * (1.0f - 1e-4f)) * lever;
  const F linear_error = LinearError(rebuilt, target);
  const F rebuilt_translation = TranslationError(rebuilt, target);
  M pass = lanes::LessEq(rebuilt_translation + linear_error * cheap_factor, tolerance);
  if (lanes::Bits(lanes::AndNot(pass, ok)) != 0) {
    pass = lanes::Or(pass, ExactPass(rebuilt, target, rebuilt_translation, lever, rig.tolerance,
                                     lanes::AndNot(pass, ok)));
  }
  // The nearest lattice point over the bound: the scalar path searches its neighbours.
  const M slow = lanes::AndNot(pass, ok);

  // Sticky translation and scale: keep the previous tick's integers while the bound still holds,
  // so a rigid bone stays constant on the wire instead of carrying its parent's quantisation
  // noise (closed loop) into every delta. Same rotation integers, same rotation columns.
  {
    const I last_tr[3] = {last_ints[0][0], last_ints[0][1], last_ints[0][2]};
    const I last_sc[3] = {last_ints[1][0], last_ints[1][1], last_ints[1][2]};
    const M same_tr = lanes::And(
        lanes::EqualInt(tr_int[0], last_tr[0]),
        lanes::And(lanes::EqualInt(tr_int[1], last_tr[1]), lanes::EqualInt(tr_int[2], last_tr[2])));
    const M same_sc = lanes::And(
        lanes::EqualInt(sc_int[0], last_sc[0]),
        lanes::And(lanes::EqualInt(sc_int[1], last_sc[1]), lanes::EqualInt(sc_int[2], last_sc[2])));
    const M candidate =
        lanes::And(lanes::And(has_last, pass), lanes::AndNot(lanes::And(same_tr, same_sc), ok));
    if (lanes::Bits(candidate) != 0) {
      // The sticky candidate's X'_j: the same linear part unless a candidate's scale differs.
      Mat sticky;
      F sticky_linear = linear_error;
      const bool scale_differs = lanes::Bits(lanes::AndNot(same_sc, candidate)) != 0;
      if (scale_differs) {
        Mat sticky_local;
        ComposeLinear(rebuilt_rot, last_sc, scale_step, sticky_local);
        for (int r = 0; r < 3; ++r) sticky_local.m[r][3] = rebuilt_local.m[r][3];
        Product(parent, sticky_local, sticky);
        sticky_linear = LinearError(sticky, target);
      }
      F t[3];
      for (int r = 0; r < 3; ++r) t[r] = lanes::ToFloat(last_tr[r]) * translation_step;
      for (int r = 0; r < 3; ++r) {
        sticky.m[r][3] =
            parent.m[r][0] * t[0] + parent.m[r][1] * t[1] + parent.m[r][2] * t[2] + parent.m[r][3];
      }
      const F sticky_translation = TranslationError(sticky, target);
      M accept = lanes::And(
          candidate, lanes::LessEq(sticky_translation + sticky_linear * cheap_factor, tolerance));
      // Over the cheap bound but maybe not over the exact one.
      const M maybe = lanes::AndNot(
          accept,
          lanes::And(candidate,
                     lanes::LessEq(sticky_translation + sticky_linear * low_factor, tolerance)));
      if (lanes::Bits(maybe) != 0) {
        for (int r = 0; r < 3 && !scale_differs; ++r) {
          for (int c = 0; c < 3; ++c) sticky.m[r][c] = rebuilt.m[r][c];
        }
        accept = lanes::Or(
            accept, ExactPass(sticky, target, sticky_translation, lever, rig.tolerance, maybe));
      }
      for (int k = 0; k < 3; ++k) {
        tr_int[k] = lanes::Select(accept, last_tr[k], tr_int[k]);
        sc_int[k] = lanes::Select(accept, last_sc[k], sc_int[k]);
      }
      for (int r = 0; r < 3; ++r) {
        rebuilt.m[r][3] = lanes::Select(accept, sticky.m[r][3], rebuilt.m[r][3]);
        for (int c = 0; c < 3 && scale_differs; ++c) {
          rebuilt.m[r][c] = lanes::Select(accept, sticky.m[r][c], rebuilt.m[r][c]);
        }
      }
    }
  }

  // Outputs: X'_j into each job's joint_mesh, the integers into its pose.
  Scatter(rebuilt, mesh);
  {
    const I first[4] = {rot_int[0], rot_int[1], rot_int[2], tr_int[0]};
    const I second[4] = {tr_int[1], tr_int[2], sc_int[0], sc_int[1]};
    lanes::ScatterInts(first, out, 0);
    lanes::ScatterInts(second, out, 16);
    alignas(32) int32_t last_scale_int[kLanes], dropped[kLanes];
    std::memcpy(last_scale_int, &sc_int[2], sizeof(last_scale_int));
    std::memcpy(dropped, &index, sizeof(dropped));
    for (int l = 0; l < kLanes; ++l) {
      QuantizedJoint& q = *reinterpret_cast<QuantizedJoint*>(out[l]);
      q.scale[2] = last_scale_int[l];
      q.rotation_index = static_cast<uint8_t>(dropped[l]);
    }
  }
  // Lanes that failed or that the scalar path decides (rare).
  int rest = (~lanes::Bits(ok) | lanes::Bits(slow)) & ((1 << count) - 1);
  while (rest != 0) {
    const int l = std::countr_zero(static_cast<unsigned>(rest));
    rest &= rest - 1;
    const Pair& pair = pairs[l];
    if ((lanes::Bits(ok) >> l & 1) == 0) {
      ctx.failed[pair.job] = true;
      continue;
    }
    const JobLanes& job = ctx.jobs[pair.job];
    const int j = pair.joint;
    const int p = rig.parents[j];
    if (!SlowJoint(rig, j, job.palette[j] * rig.binds[j], p >= 0 ? &job.mesh[p] : nullptr,
                   job.has_previous ? &job.last[j] : nullptr, job.out[j], job.mesh[j])) {
      ctx.failed[pair.job] = true;
    }
  }
}
