// lib/camera: a frame's exposure instant from the camera's timestamp, in each clock mode; and
// the windowed second minimum it shares with FrameClock.
#include <cmath>
#include <random>

#include "camera/exposure_clock.h"
#include "core/second_min.h"
#include "sgtest.h"

namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kPeriod = 20 * kMs;              // 50 fps
constexpr int64_t kHost0 = 1797956059000000000ll;  // a CLOCK_REALTIME instant
constexpr int64_t kLeader = 3 * kMs;               // exposure + read-out to the leader

// A free-running camera clock: its own zero, 50 ppm fast.
int64_t Device(int64_t host_ns) {
  return 123456789 + static_cast<int64_t>(std::llround((host_ns - kHost0) * (1.0 + 50e-6)));
}

}  // namespace

GST_START_TEST(test_second_min) {
  sg::WindowedSecondMin m;
  ck_assert_int_eq(m.Value(), 0);
  m.Push(0, 7);
  ck_assert_int_eq(m.Value(), 7);  // one sample: itself
  m.Push(1, 3);
  m.Push(2, 5);
  m.Push(3, 9);
  ck_assert_int_eq(m.Value(), 5);  // the smallest (3) is not trusted alone
  m.DropBefore(2);                 // 3 is gone
  ck_assert_int_eq(m.Value(), 9);
  ck_assert_uint_eq(m.size(), 2);
}
GST_END_TEST;

// A free-running camera: after a second of frames the fitted exposure is within 0.1 ms of the
// truth, however late most frames arrive, and no stamp is ever after its frame's arrival.
GST_START_TEST(test_fitted_follows_a_free_running_clock) {
  std::mt19937 rng(4);
  // The leader's delay: 0-0.2 ms of network and wake-up jitter, and one frame in three waits
  // longer (a busy host: 3 ms on average, up to tens).
  std::uniform_real_distribution<double> jitter_ms(0.0, 0.2), u(0.0, 1.0);
  std::exponential_distribution<double> queue_ms(1.0 / 3.0);
  sg::ExposureClock clock(sg::CameraClock::kFitted, kLeader);
  double worst_after_1s = 0, worst_first_s = 0;
  for (int k = 0; k < 600; ++k) {
    const int64_t exposure = kHost0 + k * kPeriod;
    int64_t extra =
        static_cast<int64_t>((jitter_ms(rng) + (u(rng) < 1.0 / 3.0 ? queue_ms(rng) : 0.0)) * kMs);
    if (k < 5) extra = (5 - k) * kPeriod;  // the first frames wait in a queue at start
    const sg::FrameTimes t{Device(exposure), exposure + kLeader + extra};
    const int64_t e = clock.Exposure(t);
    ck_assert_int_le(e, t.arrival_ns);
    const double err_ms = std::fabs(double(e - exposure)) / kMs;
    (k >= 50 ? worst_after_1s : worst_first_s) =
        std::max(k >= 50 ? worst_after_1s : worst_first_s, err_ms);
  }
  std::printf("fitted: worst error %.3f ms in the first second, %.3f ms after\n", worst_first_s,
              worst_after_1s);
  ck_assert_msg(worst_after_1s < 0.1, "fitted exposure %.3f ms off", worst_after_1s);
  ck_assert_uint_eq(clock.restarts(), 0);
}
GST_END_TEST;

// A camera that restarts its clock (a new acquisition, a power cycle): the fit starts over and
// is right again within a second.
GST_START_TEST(test_fitted_restarts_when_the_clock_goes_back) {
  sg::ExposureClock clock(sg::CameraClock::kFitted, kLeader);
  for (int k = 0; k < 200; ++k) {
    const int64_t exposure = kHost0 + k * kPeriod;
    const int64_t device = k < 100 ? Device(exposure) : exposure - kHost0 - 100 * kPeriod;
    const int64_t e = clock.Exposure({device, exposure + kLeader + (k % 3) * kMs});
    if (k > 150) ck_assert_int_le(std::llabs(e - exposure), kMs / 10);
  }
  ck_assert_uint_eq(clock.restarts(), 1);
}
GST_END_TEST;

// A frame that waited 300 ms (a busy host) keeps the fit: its stamp is still its exposure, and
// the next frames' too. A camera clock that jumps ahead restarts the fit.
GST_START_TEST(test_fitted_keeps_the_fit_through_a_late_frame) {
  sg::ExposureClock clock(sg::CameraClock::kFitted, kLeader);
  for (int k = 0; k < 150; ++k) {
    const int64_t exposure = kHost0 + k * kPeriod;
    const int64_t late = k == 100 ? 300 * kMs : (k % 3) * kMs / 10;
    const int64_t e = clock.Exposure({Device(exposure), exposure + kLeader + late});
    if (k >= 60) ck_assert_int_le(std::llabs(e - exposure), kMs / 10);
  }
  ck_assert_uint_eq(clock.restarts(), 0);
  const int64_t exposure = kHost0 + 150 * kPeriod;
  clock.Exposure({Device(exposure) + 5000 * kMs, exposure + kLeader});
  ck_assert_uint_eq(clock.restarts(), 1);
}
GST_END_TEST;

// Synchronised clocks are taken as they are: realtime as is, TAI less the kernel's offset.
GST_START_TEST(test_synchronised_clocks) {
  const int64_t exposure = kHost0 + 7 * kPeriod, arrival = exposure + 25 * kMs;
  sg::ExposureClock rt(sg::CameraClock::kRealtime);
  ck_assert_int_eq(rt.Exposure({exposure, arrival}), exposure);
  constexpr int64_t kTaiOffset = 37000000000ll;  // TAI - UTC since 2017
  sg::ExposureClock tai(sg::CameraClock::kTai, 0, kTaiOffset);
  ck_assert_int_eq(tai.Exposure({exposure + kTaiOffset, arrival}), exposure);
  ck_assert(rt.fallback_reason().empty() && tai.fallback_reason().empty());
  // A timestamp after the arrival (a clock slightly ahead) is clamped to the arrival.
  ck_assert_int_eq(rt.Exposure({arrival + kMs, arrival}), arrival);
  sg::ExposureClock arrival_mode(sg::CameraClock::kArrival, kLeader);
  ck_assert_int_eq(arrival_mode.Exposure({0, arrival}), arrival - kLeader);
}
GST_END_TEST;

// camera-clock=realtime on a camera whose clock is not the host's: said once, then fitted.
GST_START_TEST(test_unsynchronised_camera_falls_back_to_fitted) {
  sg::ExposureClock clock(sg::CameraClock::kRealtime, kLeader);
  for (int k = 0; k < 120; ++k) {
    const int64_t exposure = kHost0 + k * kPeriod;
    const int64_t e = clock.Exposure({Device(exposure), exposure + kLeader + (k % 4) * kMs});
    if (k >= 60) ck_assert_int_le(std::llabs(e - exposure), kMs / 10);
  }
  ck_assert(clock.mode() == sg::CameraClock::kFitted);
  ck_assert_msg(clock.fallback_reason().find("not synchronised") != std::string::npos, "%s",
                clock.fallback_reason().c_str());
}
GST_END_TEST;

static Suite *camera_suite(void) {
  Suite *s = suite_create("camera");
  TCase *tc = tcase_create("general");
  suite_add_tcase(s, tc);
  tcase_add_test(tc, test_second_min);
  tcase_add_test(tc, test_fitted_follows_a_free_running_clock);
  tcase_add_test(tc, test_fitted_restarts_when_the_clock_goes_back);
  tcase_add_test(tc, test_fitted_keeps_the_fit_through_a_late_frame);
  tcase_add_test(tc, test_synchronised_clocks);
  tcase_add_test(tc, test_unsynchronised_camera_falls_back_to_fitted);
  return s;
}

GST_CHECK_MAIN(camera);
