// The daemon's glue without the controller loop: lock-free queue, UDP endpoint (drain, allow-list,
// newest sample through the intake), config loading exit codes, JSON helpers.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <cmath>
#include <fstream>
#include <thread>
#include <time.h>
#include <chrono>

#include "runtime/daemon_io.hpp"
#include "runtime/rt.hpp"
#include "runtime/spsc_queue.hpp"
#include "runtime/summary_json.hpp"
#include "runtime/udp.hpp"

namespace skid {
namespace {

// Unique per process: two builds may run their tests at the same time.
std::string tmp_path(const std::string& name) {
  return ::testing::TempDir() + "skid" + std::to_string(::getpid()) + "_" + name;
}

TEST(SpscQueue, KeepsOrderAndCountsWhatDoesNotFit) {
  SpscQueue<int, 8> q;
  for (int i = 0; i < 10; ++i) q.push(i);
  EXPECT_EQ(q.dropped(), 2);
  int v;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(q.pop(&v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.pop(&v));
}

TEST(SpscQueue, TwoThreadsSeeEveryValueOnce) {
  SpscQueue<long, 64> q;
  const long n = 200000;
  long sum = 0, got = 0;
  std::thread consumer([&] {
    long v;
    while (got < n - q.dropped()) {
      if (q.pop(&v)) {
        sum += v;
        ++got;
      }
    }
  });
  long pushed_sum = 0;
  for (long i = 0; i < n; ++i)
    if (q.push(i)) pushed_sum += i;
  consumer.join();
  EXPECT_EQ(got + q.dropped(), n);
  EXPECT_EQ(sum, pushed_sum);
}

class UdpTest : public ::testing::Test {
 protected:
  // rx and tx on loopback (free ports), `to` = rx's address.
  void open_pair(UdpEndpoint* rx, UdpEndpoint* tx, boost::asio::ip::udp::endpoint* to,
                 int rx_buffer_bytes = 0) {
    std::string err;
    ASSERT_TRUE(rx->open("127.0.0.1", 0, {}, &err, rx_buffer_bytes)) << err;
    ASSERT_TRUE(tx->open("127.0.0.1", 0, {}, &err)) << err;
    ASSERT_TRUE(UdpEndpoint::make_endpoint("127.0.0.1", rx->local_port(), to, &err)) << err;
  }
  boost::asio::io_context io_;
};

TEST_F(UdpTest, DrainReadsEverythingAndDropsForeignSenders) {
  UdpEndpoint rx(io_), good(io_), foreign(io_);
  std::string err;
  ASSERT_TRUE(rx.open("127.0.0.1", 0, {"127.0.0.1"}, &err)) << err;
  ASSERT_TRUE(good.open("127.0.0.1", 0, {}, &err)) << err;
  ASSERT_TRUE(foreign.open("127.0.0.2", 0, {}, &err)) << err;  // all of 127/8 is loopback
  boost::asio::ip::udp::endpoint to;
  ASSERT_TRUE(UdpEndpoint::make_endpoint("127.0.0.1", rx.local_port(), &to, &err));
  for (uint8_t i = 0; i < 50; ++i) ASSERT_TRUE(good.send_to(&i, 1, to));
  for (uint8_t i = 0; i < 10; ++i) ASSERT_TRUE(foreign.send_to(&i, 1, to));
  int seen = 0, last = -1;
  const int n = rx.drain([&](const uint8_t* p, std::size_t size, int64_t, const auto&) {
    ++seen;
    EXPECT_EQ(size, 1u);
    last = p[0];
  });
  EXPECT_EQ(n, 60);
  EXPECT_EQ(seen, 50);
  EXPECT_EQ(last, 49);
  EXPECT_EQ(rx.foreign_dropped(), 10);
  EXPECT_EQ(rx.drain([&](const uint8_t*, std::size_t, int64_t, const auto&) { ++seen; }), 0)
      << "empty socket: drain returns at once";
}

TEST_F(UdpTest, DrainIsBoundedPerCall) {
  UdpEndpoint rx(io_), tx(io_);
  boost::asio::ip::udp::endpoint to;
  ASSERT_NO_FATAL_FAILURE(open_pair(&rx, &tx, &to));
  const uint8_t b = 1;
  for (int i = 0; i < 30; ++i) tx.send_to(&b, 1, to);
  auto nop = [](const uint8_t*, std::size_t, int64_t, const auto&) {};
  EXPECT_EQ(rx.drain(nop, 20), 20);
  EXPECT_EQ(rx.drain(nop, 20), 10);
}

TEST(ClockConversion, RealtimeStampLandsOnTheMonotonicClock) {
  // Synthetic clocks: realtime = monotonic + 1000 s; the offset was sampled in a 400 ns window.
  const int64_t k = 1000'000'000'000;
  const ClockOffset o = clock_offset_from(5'000'000'000, 5'000'000'200 + k, 5'000'000'400);
  EXPECT_EQ(o.offset_ns, k);
  EXPECT_EQ(o.error_ns, 200);
  // A datagram stamped 50 ms before "now" (realtime) is 50 ms old on the monotonic clock.
  EXPECT_EQ(realtime_to_monotonic_ns(4'950'000'000 + k, o, 5'000'001'000), 4'950'000'000);
  // An NTP step backward after the stamp would put it in the future: clamped to now.
  EXPECT_EQ(realtime_to_monotonic_ns(6'000'000'000 + k, o, 5'000'001'000), 5'000'001'000);
  // The real clocks: a realtime read converted agrees with a monotonic read taken around it,
  // within the sampled error plus the reads' own spread.
  const ClockOffset live = sample_clock_offset();
  EXPECT_GE(live.error_ns, 0);
  const int64_t m0 = rt::now_ns();
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  const int64_t m1 = rt::now_ns();
  const int64_t mono = realtime_to_monotonic_ns(ts.tv_sec * 1000000000LL + ts.tv_nsec, live, m1);
  EXPECT_GE(mono, m0 - live.error_ns - 1000000) << "1 ms margin: no NTP step expected in a test";
  EXPECT_LE(mono, m1);
}

TEST_F(UdpTest, ReceiveTimeIsTheKernelsNotTheReaders) {
  UdpEndpoint rx(io_), tx(io_);
  boost::asio::ip::udp::endpoint to;
  ASSERT_NO_FATAL_FAILURE(open_pair(&rx, &tx, &to));
  const uint8_t b = 7;
  // Linux turns receive stamping on for the whole system through deferred work after the first
  // socket asks for it; until then a datagram is stamped when it is read. Wait for that (a probe
  // held 5 ms shows its age), at most 2 s.
  int64_t probe_age = 0;
  for (int i = 0; i < 400 && probe_age < 5'000'000; ++i) {
    ASSERT_TRUE(tx.send_to(&b, 1, to));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    int64_t t = 0;
    rx.drain([&](const uint8_t*, std::size_t, int64_t rx_t, const auto&) { t = rx_t; });
    probe_age = rt::now_ns() - t;
  }
  ASSERT_GE(probe_age, 5'000'000) << "kernel receive stamping never took effect";
  const int64_t sent = rt::now_ns();
  ASSERT_TRUE(tx.send_to(&b, 1, to));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the reader is late
  int64_t rx_ns = 0;
  ASSERT_EQ(rx.drain([&](const uint8_t*, std::size_t, int64_t t, const auto&) { rx_ns = t; }), 1);
  const int64_t read = rt::now_ns();
  EXPECT_EQ(rx.untimestamped(), 0);
  EXPECT_GE(read - rx_ns, 50'000'000) << "age at the read >= the 50 ms the datagram waited";
  EXPECT_GE(rx_ns, sent - 1'000'000) << "not before it was sent (1 ms: the clock offset's error)";
}

TEST_F(UdpTest, ReceiveBufferIsSetAndKernelDropsAreCounted) {
  UdpEndpoint rx(io_), tx(io_);
  boost::asio::ip::udp::endpoint to;
  ASSERT_NO_FATAL_FAILURE(open_pair(&rx, &tx, &to, 8192));
  // Linux doubles the request (bookkeeping overhead); the minimum is 2304 (SOCK_MIN_RCVBUF).
  EXPECT_EQ(rx.receive_buffer_granted(), 16384);
  const uint8_t b[100] = {};
  for (int i = 0; i < 500; ++i) tx.send_to(b, sizeof b, to);  // far more than 16 kB of skbs
  auto nop = [](const uint8_t*, std::size_t, int64_t, const auto&) {};
  const int read = rx.drain(nop, 1000);
  EXPECT_GT(read, 0);
  EXPECT_LT(read, 500);
  // The kernel stamps its drop count on each datagram it queues: the drops show with the next one.
  ASSERT_TRUE(tx.send_to(b, sizeof b, to));
  EXPECT_EQ(rx.drain(nop, 1000), 1);
  EXPECT_EQ(rx.kernel_dropped(), 500 - read) << "every datagram is read or counted as dropped";
}

TEST_F(UdpTest, BadAddressesAreErrorsNotCrashes) {
  UdpEndpoint a(io_);
  std::string err;
  EXPECT_FALSE(a.open("not-an-ip", 0, {}, &err));
  EXPECT_NE(err.find("not-an-ip"), std::string::npos);
  EXPECT_FALSE(a.open("127.0.0.1", 0, {"999.1.1.1"}, &err));
  EXPECT_NE(err.find("999.1.1.1"), std::string::npos);
}

std::string write_tmp(const std::string& name, const std::string& text) {
  const std::string p = tmp_path(name);
  std::ofstream(p) << text;
  return p;
}

TEST(RtSettings, AFailureIsReportedAndTheThreadCarriesOn) {
  rt::RtResult r;
  bool ran_after = false;
  std::thread t([&] {
    rt::RtSettings s;
    s.cpu = 4095;  // no such CPU
    r = rt::apply_rt_settings(s);
    ran_after = true;
  });
  t.join();
  EXPECT_TRUE(ran_after);
  EXPECT_FALSE(r.affinity_ok);
  EXPECT_TRUE(r.fifo_ok && r.mlock_ok) << "settings not asked for are not reported";
  EXPECT_NE(r.messages.find("cpu 4095"), std::string::npos) << r.messages;
  rt::RtResult none = rt::apply_rt_settings(rt::RtSettings());
  EXPECT_TRUE(none.messages.empty());
}

// fifo_priority 0 is normal scheduling even for a thread created by a SCHED_FIFO thread (the
// async solver thread is created by the loop): it must not keep the loop's priority.
TEST(RtSettings, ZeroPriorityDropsAnInheritedRealTimePolicy) {
  int inherited = -1, after = -1;
  rt::RtResult r;
  std::thread creator([&] {
    sched_param sp{};
    sp.sched_priority = 10;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) return;  // no privilege
    std::thread child([&] {
      sched_param cur{};
      pthread_getschedparam(pthread_self(), &inherited, &cur);
      r = rt::apply_rt_settings(rt::RtSettings());
      pthread_getschedparam(pthread_self(), &after, &cur);
    });
    child.join();
  });
  creator.join();
  if (inherited == -1) GTEST_SKIP() << "SCHED_FIFO not permitted here (needs CAP_SYS_NICE)";
  EXPECT_EQ(inherited, SCHED_FIFO) << "the child inherits its creator's policy";
  EXPECT_EQ(after, SCHED_OTHER);
  EXPECT_TRUE(r.fifo_ok) << r.messages;
}

TEST(LoadConfig, ExitCodesNameTheProblem) {
  AppConfig c;
  std::string err;
  EXPECT_EQ(load_config({"/nonexistent/x.yaml"}, "", &c, &err), kExitNoInput);
  EXPECT_NE(err.find("/nonexistent/x.yaml"), std::string::npos);
  const std::string bad = write_tmp("bad_daemon.yaml", "daemon: {wheel_timeout_s: -1}\n");
  c = AppConfig();
  EXPECT_EQ(load_config({bad}, "", &c, &err), kExitConfig);
  EXPECT_NE(err.find("daemon.wheel_timeout_s"), std::string::npos) << err;
  const std::string good = write_tmp("good_daemon.yaml", "daemon: {pose_port: 40001}\n");
  c = AppConfig();
  EXPECT_EQ(load_config({good}, "", &c, &err), 0) << err;
  EXPECT_EQ(c.daemon.pose_port, 40001);
  // The shipped defaults are valid.
  c = AppConfig();
  EXPECT_EQ(load_config({}, std::string(SKID_SOURCE_DIR) + "/config/skid-nmpcd.yaml", &c, &err), 0) << err;
  c = AppConfig();
  EXPECT_EQ(load_config({}, std::string(SKID_SOURCE_DIR) + "/config/skid-sim.yaml", &c, &err), 0) << err;
}

TEST(SafetyFromConfig, DecelerationNeverExceedsTheOcpBound) {
  AppConfig c;
  c.daemon.decel_rad_s2 = 5.0;
  c.ocp.du_min = Vec2(-0.15, -0.3);
  EXPECT_DOUBLE_EQ(safety_params(c).decel_rad_s2, 0.15);
  c.daemon.decel_rad_s2 = 0.1;
  EXPECT_DOUBLE_EQ(safety_params(c).decel_rad_s2, 0.1);
  EXPECT_DOUBLE_EQ(safety_params(c).odometry_limit_s, c.daemon.odometry_limit_s);
}

TEST(Json, NonFiniteNumbersStayValidJson) {
  EXPECT_EQ(json_text(Json(std::nan(""))), "null");
  EXPECT_EQ(json_text(Json(INFINITY)), "null");
  EXPECT_EQ(json_text(Json(1.5)), "1.5");
  EXPECT_EQ(json_text(Json("a\"b\\c\n")), "\"a\\\"b\\\\c\\n\"");
  protocol::RejectCounters rc;
  rc.add(protocol::RejectReason::kNone);
  rc.add(protocol::RejectReason::kBadCrc);
  const std::string j = json_text(json_counts(rc));
  EXPECT_NE(j.find("\"received\": 2"), std::string::npos) << j;
  EXPECT_NE(j.find("\"bad_crc\": 1"), std::string::npos) << j;
}

}  // namespace
}  // namespace skid
