// Stereo observations for the tests of the observation CSV (tests/core/test_observation_csv.cpp,
// tests/elements/test_posesink.cpp): pairs with every case a view can be in, and a field-by-field
// comparison of a pair with the one read back.
#pragma once

#include <random>
#include <vector>

#include "core/wire.h"
#include "sgtest.h"

// Pair number N of a stream at 50 fps; the cases cycle with N:
//   0: two markers left, one right     1: left present without markers, right absent
//   2: both views absent               3: left absent, one marker right
// Corners and sharpness are drawn from a generator seeded with N, at sub-pixel values far from
// the 6 decimals the CSV keeps.
inline sg::StereoObservation SgSamplePair(int n) {
  std::mt19937 rng(1000 + n);
  std::uniform_real_distribution<double> px(0.0, 1919.999);
  std::uniform_real_distribution<float> sharp(0.f, 500.f);
  sg::StereoObservation p;
  p.pts_ns = 1000000000ull + 20000000ull * n;
  p.sequence = 100 + n;
  p.width = 1920;
  p.height = 1200;
  auto view = [&](sg::ViewObservation *v, bool present, int markers, uint64_t skew_ns) {
    v->present = present;
    v->pts_ns = present ? p.pts_ns + skew_ns : 0;
    for (int m = 0; m < markers; ++m) {
      sg::MarkerObservation o;
      o.id = 3 * m + n % 7;
      for (auto &c : o.corners) c = {px(rng), px(rng) * 1200.0 / 1920.0};
      o.sharpness = sharp(rng);
      v->markers.push_back(o);
    }
  };
  switch (n % 4) {
    case 0:
      view(&p.left, true, 2, 0);
      view(&p.right, true, 1, 150000);
      break;
    case 1:
      view(&p.left, true, 0, 3);
      view(&p.right, false, 0, 0);
      break;
    case 2:
      view(&p.left, false, 0, 0);
      view(&p.right, false, 0, 0);
      break;
    default:
      view(&p.left, false, 0, 0);
      view(&p.right, true, 1, 999);
  }
  return p;
}

// Every field of GOT equals WANT's; corners to the CSV's 6 decimals, sharpness exactly.
inline void SgAssertSamePair(const sg::StereoObservation &got, const sg::StereoObservation &want) {
  ck_assert_uint_eq(got.pts_ns, want.pts_ns);
  ck_assert_uint_eq(got.sequence, want.sequence);
  ck_assert_uint_eq(got.width, want.width);
  ck_assert_uint_eq(got.height, want.height);
  const sg::ViewObservation *g[2] = {&got.left, &got.right}, *w[2] = {&want.left, &want.right};
  for (int v = 0; v < 2; ++v) {
    ck_assert_int_eq(g[v]->present, w[v]->present);
    ck_assert_uint_eq(g[v]->pts_ns, w[v]->pts_ns);
    ck_assert_uint_eq(g[v]->markers.size(), w[v]->markers.size());
    for (size_t m = 0; m < w[v]->markers.size(); ++m) {
      const sg::MarkerObservation &a = g[v]->markers[m], &b = w[v]->markers[m];
      ck_assert_int_eq(a.id, b.id);
      for (int k = 0; k < 4; ++k) {
        SG_ASSERT_NEAR(a.corners[k].x, b.corners[k].x, 5.0001e-7);
        SG_ASSERT_NEAR(a.corners[k].y, b.corners[k].y, 5.0001e-7);
      }
      ck_assert_msg(a.sharpness == b.sharpness, "sharpness %.9g != %.9g", a.sharpness, b.sharpness);
    }
  }
}
