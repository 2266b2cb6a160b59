// OperatorServer on a real localhost port against a fake loop (tests/operator/fake_loop.hpp):
// mission checks, the lease and its heartbeat, Watch, a loop that does not answer, the token,
// and skid-nmpcctl's exit codes.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <thread>

#include "operator/fake_loop.hpp"
#include "skid-nmpcd/operator/operator_server.hpp"
#include "skid/operator/v1/operator.grpc.pb.h"

extern char** environ;

namespace skid {
namespace {

namespace v1 = ::skid::operator_::v1;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string temp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "operator_" + std::to_string(::getpid()) + "_" + name;
}

class OperatorServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.operator_interface.listen = "127.0.0.1:0";
    config_.operator_interface.lease_timeout_s = 0.4;
  }
  void TearDown() override { shut(); }

  // Starts the fake loop and the server; false and a failure when start() refuses.
  void begin(bool missions_allowed = true) {
    loop_ = std::make_unique<test::FakeLoop>(&link_);
    server_ = std::make_unique<OperatorServer>(
        config_, &link_,
        [this](LogLevel, const std::string& line) {
          std::lock_guard<std::mutex> lock(log_mutex_);
          log_.push_back(line);
        },
        missions_allowed, test::fake_mission_factory(&refuse_));
    std::string error;
    ASSERT_TRUE(server_->start(&error)) << error;
    ASSERT_GT(server_->port(), 0);
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->port()),
                                   grpc::InsecureChannelCredentials());
    stub_ = v1::Operator::NewStub(channel_);
  }

  void shut() {
    if (loop_) loop_->stop();  // the loop first: the server then frees what it retired
    if (server_) server_->stop();
    server_.reset();
    loop_.reset();
  }

  std::vector<std::string> log_lines() {
    std::lock_guard<std::mutex> lock(log_mutex_);
    return log_;
  }

  static void deadline(grpc::ClientContext* c, double s = 5.0) {
    c->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(static_cast<long>(s * 1000)));
  }

  // A straight 10 m path along +x of n points.
  static v1::LoadMissionRequest line_request(int n = 11) {
    v1::LoadMissionRequest r;
    for (int i = 0; i < n; ++i) {
      v1::Point* p = r.mutable_points()->add_point();
      p->set_x_m(10.0 * i / (n - 1));
      p->set_y_m(0.0);
    }
    r.mutable_points()->set_timed(false);
    return r;
  }
  static v1::LoadMissionRequest timed_request(int n = 11) {
    v1::LoadMissionRequest r;
    for (int i = 0; i < n; ++i) {
      v1::Point* p = r.mutable_points()->add_point();
      p->set_t_s(4.0 * i);
      p->set_x_m(1.0 * i);
      p->set_y_m(0.0);
    }
    r.mutable_points()->set_timed(true);
    return r;
  }

  grpc::Status load(const v1::LoadMissionRequest& r, v1::LoadMissionReply* reply = nullptr) {
    v1::LoadMissionReply local;
    grpc::ClientContext c;
    deadline(&c);
    return stub_->LoadMission(&c, r, reply ? reply : &local);
  }
  grpc::Status start(const std::string& lease = "", v1::CommandReply* reply = nullptr) {
    v1::StartRequest r;
    r.set_lease_id(lease);
    v1::CommandReply local;
    grpc::ClientContext c;
    deadline(&c);
    return stub_->Start(&c, r, reply ? reply : &local);
  }
  grpc::Status pause(const std::string& lease = "") {
    v1::CommandRequest r;
    r.set_lease_id(lease);
    v1::CommandReply reply;
    grpc::ClientContext c;
    deadline(&c);
    return stub_->Pause(&c, r, &reply);
  }
  grpc::Status acquire(const std::string& client, bool take_over, std::string* id) {
    v1::AcquireLeaseRequest r;
    r.set_client(client);
    r.set_take_over(take_over);
    v1::LeaseReply reply;
    grpc::ClientContext c;
    deadline(&c);
    grpc::Status s = stub_->AcquireLease(&c, r, &reply);
    if (id) *id = reply.lease_id();
    return s;
  }
  grpc::Status keep_alive(const std::string& id) {
    v1::LeaseRequest r;
    r.set_lease_id(id);
    v1::LeaseReply reply;
    grpc::ClientContext c;
    deadline(&c);
    return stub_->KeepAlive(&c, r, &reply);
  }
  v1::Status status() {
    v1::Status s;
    grpc::ClientContext c;
    deadline(&c);
    EXPECT_TRUE(stub_->GetStatus(&c, v1::StatusRequest(), &s).ok());
    return s;
  }
  // Waits up to `s` for the fake loop to have received `n` of `c`.
  bool wait_for(OperatorCommand c, size_t n, double s) {
    const auto t0 = Clock::now();
    while (seconds_since(t0) < s) {
      if (loop_->count(c) >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }

  AppConfig config_;
  OperatorLink link_;
  std::atomic<bool> refuse_{false};
  std::unique_ptr<test::FakeLoop> loop_;
  std::unique_ptr<OperatorServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Operator::Stub> stub_;
  std::mutex log_mutex_;
  std::vector<std::string> log_;
};

// --- missions ---------------------------------------------------------------------------

TEST_F(OperatorServerTest, LoadsAPathAndStartsIt) {
  begin();
  v1::LoadMissionRequest r = line_request();
  r.set_mission_id("line");
  v1::LoadMissionReply reply;
  ASSERT_TRUE(load(r, &reply).ok());
  EXPECT_EQ(reply.mission_id(), "line");
  EXPECT_NEAR(reply.length_m(), 10.0, 0.05);
  // At trajectory.cruise_speed_mps (0.25 m/s) with no preparation: about 40 s.
  EXPECT_NEAR(reply.duration_s(), 10.0 / config_.trajectory.cruise_speed_mps, 1.0);
  EXPECT_EQ(status().loaded_mission_id(), "line");
  v1::CommandReply started;
  ASSERT_TRUE(start("", &started).ok());
  EXPECT_EQ(started.mission_id(), "line");
  EXPECT_EQ(started.mode(), v1::MODE_RUN);
  const auto got = loop_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].command, OperatorCommand::kStart);
  EXPECT_EQ(got[0].mission_id, "line");
  EXPECT_EQ(status().loaded_mission_id(), "");  // handed over
}

TEST_F(OperatorServerTest, TwoPointsAreALine) {
  begin();
  v1::LoadMissionReply reply;
  const grpc::Status s = load(line_request(2), &reply);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_NEAR(reply.length_m(), 10.0, 0.05);
  EXPECT_FALSE(reply.mission_id().empty());
}

TEST_F(OperatorServerTest, SpeedLimitSlowsATimedTrajectory) {
  begin();
  v1::LoadMissionReply fast, slow;
  ASSERT_TRUE(load(timed_request(), &fast).ok());
  v1::LoadMissionRequest r = timed_request();
  r.set_max_speed_mps(0.125);  // half of its 0.25 m/s
  ASSERT_TRUE(load(r, &slow).ok());
  EXPECT_NEAR(slow.duration_s(), 2.0 * fast.duration_s(), 0.1 * fast.duration_s());
  EXPECT_NEAR(slow.length_m(), fast.length_m(), 0.05);
}

void expect_refused(const grpc::Status& s, grpc::StatusCode code,
                    const std::vector<std::string>& words) {
  EXPECT_EQ(s.error_code(), code) << s.error_message();
  for (const std::string& w : words)
    EXPECT_NE(s.error_message().find(w), std::string::npos)
        << "'" << w << "' missing from: " << s.error_message();
}

TEST_F(OperatorServerTest, BadMissionsAreRefusedNamingThePointAndTheRule) {
  config_.operator_interface.max_points = 20;
  begin();
  const auto invalid = grpc::StatusCode::INVALID_ARGUMENT;
  {
    v1::LoadMissionRequest r = line_request();
    r.mutable_points()->mutable_point(2)->set_x_m(std::numeric_limits<double>::quiet_NaN());
    expect_refused(load(r), invalid, {"point 2", "x_m", "not finite"});
  }
  {
    v1::LoadMissionRequest r = timed_request();
    r.mutable_points()->mutable_point(3)->set_t_s(r.points().point(2).t_s());
    expect_refused(load(r), invalid, {"point 3", "t_s", "does not increase"});
  }
  expect_refused(load(line_request(21)), invalid, {"21 points", "operator.max_points (20)"});
  expect_refused(load(line_request(1)), invalid, {"at least 2", "got 1"});
  {
    v1::LoadMissionRequest r;
    r.mutable_points();  // empty
    expect_refused(load(r), invalid, {"at least 2", "got 0"});
  }
  {
    v1::LoadMissionRequest r = line_request();
    r.mutable_points()->mutable_point(0)->set_alpha_rad(0.0);
    expect_refused(load(r), invalid, {"point 1", "alpha_rad", "every point or on none"});
  }
  {
    v1::LoadMissionRequest r;
    r.set_file("/nonexistent/skid/path.csv");
    expect_refused(load(r), invalid, {"/nonexistent/skid/path.csv"});
  }
  expect_refused(load(v1::LoadMissionRequest()), invalid, {"no source"});
  {
    v1::LoadMissionRequest r = line_request();
    r.set_direction(v1::DIRECTION_BIDIRECTIONAL);  // the default config drives forward only
    expect_refused(load(r), invalid, {"drives forward_only"});
    r.set_direction(v1::DIRECTION_FORWARD_ONLY);
    EXPECT_TRUE(load(r).ok());
  }
  {
    v1::LoadMissionRequest r = line_request();
    r.set_max_speed_mps(-1.0);
    expect_refused(load(r), invalid, {"max_speed_mps"});
  }
  refuse_ = true;  // trajectory.feasibility: reject
  expect_refused(load(line_request()), invalid, {"trajectory.feasibility: reject", "u_max"});
  refuse_ = false;
  // Nothing refused was kept as the loaded mission; the valid forward_only one was.
  EXPECT_FALSE(status().loaded_mission_id().empty());
  EXPECT_TRUE(loop_->received().empty());
}

TEST_F(OperatorServerTest, LoadingReplacesTheUnstartedMission) {
  begin();
  v1::LoadMissionRequest r = line_request();
  r.set_mission_id("a");
  ASSERT_TRUE(load(r).ok());
  r.set_mission_id("b");
  ASSERT_TRUE(load(r).ok());
  EXPECT_EQ(status().loaded_mission_id(), "b");
  v1::StartRequest wrong;
  wrong.set_mission_id("a");
  v1::CommandReply reply;
  grpc::ClientContext c;
  deadline(&c);
  expect_refused(stub_->Start(&c, wrong, &reply), grpc::StatusCode::FAILED_PRECONDITION,
                 {"'a' is not loaded", "'b'"});
}

TEST_F(OperatorServerTest, StartWithoutALoadedMissionStartsTheStartupMission) {
  begin();
  v1::CommandReply reply;
  ASSERT_TRUE(start("", &reply).ok());
  const auto got = loop_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].mission_id, "");  // null: the loop's own
}

TEST_F(OperatorServerTest, AStartRelativeMissionStartsAtTheEstimate) {
  begin();
  const Pose estimate(5.0, -3.0, 1.0);
  loop_->set_estimate(estimate, estimate);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // a snapshot with it
  v1::LoadMissionRequest r = line_request();
  r.set_frame(v1::FRAME_START_RELATIVE);
  ASSERT_TRUE(load(r).ok());
  ASSERT_TRUE(start().ok());
  const auto got = loop_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_NEAR(got[0].mission_start(0), 5.0, 1e-9);
  EXPECT_NEAR(got[0].mission_start(1), -3.0, 1e-9);
  EXPECT_NEAR(wrap_angle(got[0].mission_start(2) - 1.0), 0.0, 1e-9);
}

TEST_F(OperatorServerTest, ARefusedStartIsFailedPreconditionWithTheLoopsDetail) {
  begin();
  ASSERT_TRUE(load(line_request()).ok());
  loop_->refuse_starts = true;
  expect_refused(start(), grpc::StatusCode::FAILED_PRECONDITION, {"fake loop: refused"});
}

TEST_F(OperatorServerTest, NoMissionsUnderAsyncThreading) {
  begin(/*missions_allowed=*/false);
  expect_refused(load(line_request()), grpc::StatusCode::FAILED_PRECONDITION,
                 {"solver.threading: async"});
  EXPECT_TRUE(start().ok());  // the start-up mission still starts
}

// --- the loop --------------------------------------------------------------------------

TEST_F(OperatorServerTest, ALoopThatDoesNotAnswerIsUnavailableWithinASecond) {
  begin();
  loop_->answering = false;
  const auto t0 = Clock::now();
  const grpc::Status s = pause();
  const double took = seconds_since(t0);
  expect_refused(s, grpc::StatusCode::UNAVAILABLE, {"did not answer"});
  EXPECT_GE(took, 0.9);
  EXPECT_LT(took, 2.5);
  // Once it answers again, the stale request's late acknowledgement is not taken for a new one.
  loop_->answering = true;
  EXPECT_TRUE(start().ok());
  EXPECT_EQ(loop_->count(OperatorCommand::kStart), 1u);
}

// --- lease ------------------------------------------------------------------------------

TEST_F(OperatorServerTest, OnlyTheLeaseHolderCommands) {
  begin();
  std::string a, b;
  ASSERT_TRUE(acquire("station A", false, &a).ok());
  EXPECT_EQ(a.size(), 32u);
  expect_refused(pause(), grpc::StatusCode::PERMISSION_DENIED, {"held by 'station A'"});
  expect_refused(load(line_request()), grpc::StatusCode::PERMISSION_DENIED, {"station A"});
  expect_refused(pause("0123"), grpc::StatusCode::PERMISSION_DENIED, {"not the held one"});
  expect_refused(acquire("station B", false, &b), grpc::StatusCode::FAILED_PRECONDITION,
                 {"held by 'station A'", "take_over"});
  ASSERT_TRUE(acquire("station B", true, &b).ok());
  EXPECT_NE(a, b);
  expect_refused(start(a), grpc::StatusCode::PERMISSION_DENIED, {"station B"});
  expect_refused(keep_alive(a), grpc::StatusCode::PERMISSION_DENIED, {"not held"});
  EXPECT_TRUE(start(b).ok());
  EXPECT_TRUE(keep_alive(b).ok());
  EXPECT_EQ(status().lease().holder(), "station B");
  EXPECT_TRUE(status().lease().held());
  const auto got = loop_->received();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].by, "station B");
}

TEST_F(OperatorServerTest, RequireLeaseRefusesOneShotCalls) {
  config_.operator_interface.require_lease = true;
  begin();
  expect_refused(start(), grpc::StatusCode::PERMISSION_DENIED, {"operator.require_lease"});
  std::string id;
  ASSERT_TRUE(acquire("station", false, &id).ok());
  EXPECT_TRUE(start(id).ok());
}

TEST_F(OperatorServerTest, ALapsedLeasePausesTheMissionItStarted) {
  begin();
  std::string id;
  ASSERT_TRUE(acquire("station", false, &id).ok());
  ASSERT_TRUE(load(line_request(), nullptr).ok() == false);  // held: a one-shot load is refused
  v1::LoadMissionRequest r = line_request();
  r.set_lease_id(id);
  ASSERT_TRUE(load(r).ok());
  ASSERT_TRUE(start(id).ok());
  // Kept alive for three timeouts: no Pause.
  for (int i = 0; i < 12; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ASSERT_TRUE(keep_alive(id).ok());
  }
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 0u);
  // Then not: a Pause by the daemon within the timeout and a poll.
  const auto t0 = Clock::now();
  ASSERT_TRUE(wait_for(OperatorCommand::kPause, 1, 3.0));
  EXPECT_LT(seconds_since(t0), 1.5);
  EXPECT_EQ(loop_->received().back().by, "daemon: lease lapsed");
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 1u);  // once
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 1u);
  int lines = 0;
  for (const std::string& l : log_lines()) lines += l.find("lease lapsed") != std::string::npos;
  EXPECT_EQ(lines, 1);
  EXPECT_FALSE(status().lease().held());
}

TEST_F(OperatorServerTest, ALapsedLeaseStopsTheMissionUnderOnLeaseLostStop) {
  config_.operator_interface.on_lease_lost = LeaseLost::kStop;
  begin();
  std::string id;
  ASSERT_TRUE(acquire("station", false, &id).ok());
  ASSERT_TRUE(start(id).ok());
  ASSERT_TRUE(wait_for(OperatorCommand::kAbort, 1, 3.0));
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 0u);
}

TEST_F(OperatorServerTest, ATakeOverTakesTheHeartbeatWithIt) {
  begin();
  std::string a, b;
  ASSERT_TRUE(acquire("station A", false, &a).ok());
  ASSERT_TRUE(start(a).ok());
  ASSERT_TRUE(acquire("station B", true, &b).ok());
  // A's lease is gone; B keeps its own alive for three timeouts: no Pause.
  for (int i = 0; i < 12; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ASSERT_TRUE(keep_alive(b).ok());
  }
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 0u);
  ASSERT_TRUE(wait_for(OperatorCommand::kPause, 1, 3.0));  // B stops: its lapse pauses
}

TEST_F(OperatorServerTest, AReleasedLeaseLeavesTheMissionRunning) {
  begin();
  std::string id;
  ASSERT_TRUE(acquire("station", false, &id).ok());
  ASSERT_TRUE(start(id).ok());
  v1::LeaseRequest r;
  r.set_lease_id(id);
  v1::LeaseReply reply;
  grpc::ClientContext c;
  deadline(&c);
  ASSERT_TRUE(stub_->ReleaseLease(&c, r, &reply).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 0u);
  EXPECT_TRUE(pause().ok());  // free again: a one-shot call is allowed
}

TEST_F(OperatorServerTest, AOneShotMissionHasNoHeartbeat) {
  begin();
  ASSERT_TRUE(start().ok());
  std::string id;
  ASSERT_TRUE(acquire("station", false, &id).ok());  // a lease that then lapses
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  EXPECT_EQ(loop_->count(OperatorCommand::kPause), 0u);
  EXPECT_EQ(loop_->count(OperatorCommand::kAbort), 0u);
}

// --- status and Watch -------------------------------------------------------------------

TEST_F(OperatorServerTest, StatusCarriesTheSnapshotAndTheErrorInTheReferenceFrame) {
  begin();
  // The reference heads +y; the estimate is 0.5 m to its right (+x) and 0.2 m ahead.
  loop_->set_estimate(Pose(1.5, 2.2, M_PI / 2 + 0.1), Pose(1.0, 2.0, M_PI / 2));
  ASSERT_TRUE(start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  const v1::Status s = status();
  EXPECT_EQ(s.mode(), v1::MODE_RUN);
  EXPECT_EQ(s.mission_id(), "startup");
  EXPECT_NEAR(s.error().cross_track_m(), -0.5, 1e-9);
  EXPECT_NEAR(s.error().along_track_m(), 0.2, 1e-9);
  EXPECT_NEAR(s.error().heading_rad(), 0.1, 1e-9);
  EXPECT_NEAR(s.progress().eta_s(), 60.0, 1e-9);
  EXPECT_NEAR(s.progress().distance_left_m(), 12.0, 1e-9);
  ASSERT_EQ(s.covariance_size(), 9);
  EXPECT_NEAR(s.covariance(4), 0.01, 1e-12);
  EXPECT_EQ(s.plan_size(), 3);
  ASSERT_EQ(s.results_size(), 1);
  EXPECT_EQ(s.results(0).outcome(), "completed");
  EXPECT_EQ(s.hold_reason(), "");
}

TEST_F(OperatorServerTest, HoldReasonInWaitData) {
  begin();
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  const v1::Status s = status();
  EXPECT_EQ(s.mode(), v1::MODE_WAIT_DATA);
  EXPECT_EQ(s.hold_reason(), "no mission");
}

TEST_F(OperatorServerTest, WatchDeliversItsRateAndEndsWhenTheClientCancels) {
  begin();
  grpc::ClientContext c;
  v1::WatchRequest r;
  r.set_rate_hz(50.0);
  auto reader = stub_->Watch(&c, r);
  v1::Status s;
  ASSERT_TRUE(reader->Read(&s));  // the first one at once
  const auto t0 = Clock::now();
  int n = 0;
  while (seconds_since(t0) < 1.0 && reader->Read(&s)) ++n;
  // 50 in the second; a loaded machine may deliver fewer, never a burst of more.
  EXPECT_GE(n, 30);
  EXPECT_LE(n, 53);
  c.TryCancel();
  while (reader->Read(&s)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(start().ok());  // the server goes on
}

// A Watch client that never reads holds only its own stream: the others' calls and streams go
// on at their pace, and stop() still ends it.
TEST_F(OperatorServerTest, AWatchClientThatDoesNotReadBlocksOnlyItself) {
  begin();
  auto idle_channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->port()),
                                          grpc::InsecureChannelCredentials());
  auto idle_stub = v1::Operator::NewStub(idle_channel);
  grpc::ClientContext idle_context;
  v1::WatchRequest fast;
  fast.set_rate_hz(50.0);
  auto idle = idle_stub->Watch(&idle_context, fast);  // never read
  grpc::ClientContext c;
  v1::WatchRequest r;
  r.set_rate_hz(20.0);
  auto reader = stub_->Watch(&c, r);
  const auto t0 = Clock::now();
  int n = 0;
  double slowest_call_s = 0.0;
  v1::Status s;
  while (seconds_since(t0) < 2.0 && reader->Read(&s)) {
    ++n;
    const auto t = Clock::now();
    pause();  // refused or accepted: it answers
    status();
    slowest_call_s = std::max(slowest_call_s, seconds_since(t));
  }
  EXPECT_GE(n, 25);  // 40 in 2 s at 20 Hz
  EXPECT_LT(slowest_call_s, 0.5);
  c.TryCancel();
  while (reader->Read(&s)) {
  }
  reader->Finish();
  const auto t1 = Clock::now();
  shut();
  EXPECT_LT(seconds_since(t1), 2.5);
  idle_context.TryCancel();
}

TEST_F(OperatorServerTest, WatchRefusesARateOutside1To50) {
  begin();
  for (double rate : {0.0, 0.5, 51.0, std::numeric_limits<double>::quiet_NaN()}) {
    grpc::ClientContext c;
    v1::WatchRequest r;
    r.set_rate_hz(rate);
    auto reader = stub_->Watch(&c, r);
    v1::Status s;
    EXPECT_FALSE(reader->Read(&s));
    expect_refused(reader->Finish(), grpc::StatusCode::INVALID_ARGUMENT, {"rate_hz"});
  }
}

TEST_F(OperatorServerTest, StopEndsAWatchAtOnce) {
  begin();
  grpc::ClientContext c;
  v1::WatchRequest r;
  r.set_rate_hz(1.0);
  auto reader = stub_->Watch(&c, r);
  v1::Status s;
  ASSERT_TRUE(reader->Read(&s));
  const auto t0 = Clock::now();
  shut();
  EXPECT_LT(seconds_since(t0), 1.5);
  EXPECT_FALSE(reader->Read(&s));
}

// --- skid-nmpcctl, and a client killed mid-Watch --------------------------------------------

// Runs skid-nmpcctl with `args`; its exit code (-signal when killed), stdout into *out.
// kill_after_s > 0: SIGKILL after that long (a client that vanishes).
int run_ctl(const std::vector<std::string>& args, std::string* out = nullptr,
            double kill_after_s = 0.0) {
  const std::string out_path = temp_path("ctl_out");
  std::vector<std::string> all{SKID_NMPCCTL};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) return -1000;
  posix_spawn_file_actions_destroy(&actions);
  if (kill_after_s > 0.0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<long>(kill_after_s * 1000)));
    ::kill(pid, SIGKILL);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (out) {
    std::ifstream in(out_path);
    out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  std::remove(out_path.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

TEST_F(OperatorServerTest, AClientKilledMidWatchLeavesTheServerServing) {
  begin();
  const std::string address = "127.0.0.1:" + std::to_string(server_->port());
  std::string out;
  EXPECT_EQ(run_ctl({"--address", address, "watch", "--rate", "50"}, &out, 1.5), -SIGKILL);
  EXPECT_NE(out.find("\"mode\""), std::string::npos);  // it had been receiving
  EXPECT_TRUE(start().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(60));  // a snapshot after it
  EXPECT_EQ(status().mode(), v1::MODE_RUN);
  const auto t0 = Clock::now();
  shut();  // its stream's thread has ended: nothing to wait for
  EXPECT_LT(seconds_since(t0), 1.5);
}

TEST_F(OperatorServerTest, CtlExitCodes) {
  config_.operator_interface.max_points = 5;
  config_.operator_interface.lease_timeout_s = 30.0;  // one skid-nmpcctl process per call
  begin();
  const std::string address = "127.0.0.1:" + std::to_string(server_->port());
  std::string out;
  EXPECT_EQ(run_ctl({"--address", address, "status", "--json"}, &out), 0);
  EXPECT_NE(out.find("\"mode\":\"WAIT_DATA\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"mission_id\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"reason\""), std::string::npos) << out;
  EXPECT_EQ(run_ctl({"--address", address, "watch", "--rate", "20", "--count", "3"}, &out), 0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 3);
  const std::string csv = temp_path("path.csv");
  {
    std::ofstream f(csv);
    f << "x,y\n0,0\n1,0\n2,0\n3,0\n4,0\n5,0\n";  // 6 points, max_points 5
  }
  EXPECT_EQ(run_ctl({"--address", address, "load", csv}), 65);
  {
    std::ofstream f(csv);
    f << "x,y\n0,0\n1,0\n2,0\n";
  }
  EXPECT_EQ(run_ctl({"--address", address, "load", csv, "--id", "ctl"}, &out), 0);
  EXPECT_NE(out.find("loaded mission ctl"), std::string::npos) << out;
  EXPECT_EQ(run_ctl({"--address", address, "load", "/nonexistent.csv"}), 66);
  EXPECT_EQ(run_ctl({"--address", address, "load", "/nonexistent.csv", "--path"}), 65);
  std::string lease;
  EXPECT_EQ(run_ctl({"--address", address, "lease", "acquire", "--client", "ctl"}, &lease), 0);
  while (!lease.empty() && lease.back() == '\n') lease.pop_back();
  EXPECT_EQ(lease.size(), 32u);
  EXPECT_EQ(run_ctl({"--address", address, "start"}), 77);  // held: one-shot refused
  EXPECT_EQ(run_ctl({"--address", address, "lease", "acquire"}), 75);
  EXPECT_EQ(run_ctl({"--address", address, "start", "--lease", lease}, &out), 0);
  EXPECT_NE(out.find("mission ctl, mode RUN"), std::string::npos) << out;
  EXPECT_EQ(run_ctl({"--address", address, "lease", "release", lease}), 0);
  EXPECT_EQ(run_ctl({"--address", address, "watch", "--rate", "60"}), 64);
  EXPECT_EQ(run_ctl({"--address", address}), 64);
  loop_->answering = false;
  EXPECT_EQ(run_ctl({"--address", address, "pause"}), 69);
  loop_->answering = true;
  std::remove(csv.c_str());
  shut();
  EXPECT_EQ(run_ctl({"--address", address, "--timeout-s", "1", "status"}), 69);
}

// --- start-up checks ----------------------------------------------------------------------

TEST_F(OperatorServerTest, TokenIsRequiredWhenConfigured) {
  const std::string token = temp_path("token");
  {
    std::ofstream f(token);
    f << "s3cret-token\n";
  }
  ::chmod(token.c_str(), 0600);
  config_.operator_interface.token_file = token;
  begin();
  {
    v1::Status s;
    grpc::ClientContext c;
    deadline(&c);
    expect_refused(stub_->GetStatus(&c, v1::StatusRequest(), &s),
                   grpc::StatusCode::UNAUTHENTICATED, {"authorization: Bearer"});
  }
  {
    v1::Status s;
    grpc::ClientContext c;
    deadline(&c);
    c.AddMetadata("authorization", "Bearer wrong");
    expect_refused(stub_->GetStatus(&c, v1::StatusRequest(), &s),
                   grpc::StatusCode::UNAUTHENTICATED, {"does not match"});
  }
  {
    v1::Status s;
    grpc::ClientContext c;
    deadline(&c);
    c.AddMetadata("authorization", "Bearer s3cret-token");
    EXPECT_TRUE(stub_->GetStatus(&c, v1::StatusRequest(), &s).ok());
  }
  const std::string address = "127.0.0.1:" + std::to_string(server_->port());
  EXPECT_EQ(run_ctl({"--address", address, "status"}), 77);
  EXPECT_EQ(run_ctl({"--address", address, "--token-file", token, "status"}), 0);
  shut();
  std::remove(token.c_str());
}

TEST_F(OperatorServerTest, AWorldReadableTokenFileIsRefusedAtStart) {
  const std::string token = temp_path("token_open");
  {
    std::ofstream f(token);
    f << "s3cret\n";
  }
  ::chmod(token.c_str(), 0644);
  config_.operator_interface.token_file = token;
  OperatorServer server(config_, &link_, nullptr, true, test::fake_mission_factory());
  std::string error;
  EXPECT_FALSE(server.start(&error));
  EXPECT_NE(error.find("operator.token_file"), std::string::npos) << error;
  EXPECT_NE(error.find("chmod 600"), std::string::npos) << error;
  EXPECT_NE(error.find("0644"), std::string::npos) << error;
  std::remove(token.c_str());
  config_.operator_interface.token_file = "/nonexistent/token";
  OperatorServer missing(config_, &link_, nullptr, true, test::fake_mission_factory());
  EXPECT_FALSE(missing.start(&error));
  EXPECT_NE(error.find("/nonexistent/token"), std::string::npos) << error;
}

// TLS with a self-signed certificate (openssl's command line makes it; skipped without it).
TEST_F(OperatorServerTest, TlsServesOnlyTlsClients) {
  if (std::system("command -v openssl > /dev/null 2>&1") != 0) GTEST_SKIP() << "no openssl";
  const std::string key = temp_path("tls.key"), cert = temp_path("tls.crt");
  const std::string make = "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
                           "-addext subjectAltName=DNS:localhost -keyout " + key + " -out " + cert +
                           " > /dev/null 2>&1";
  ASSERT_EQ(std::system(make.c_str()), 0);
  ::chmod(key.c_str(), 0640);
  config_.operator_interface.tls_key_file = key;
  config_.operator_interface.tls_cert_file = cert;
  {
    OperatorServer open(config_, &link_, nullptr, true, test::fake_mission_factory());
    std::string error;
    EXPECT_FALSE(open.start(&error));
    EXPECT_NE(error.find("operator.tls_key_file"), std::string::npos) << error;
    EXPECT_NE(error.find("0640"), std::string::npos) << error;
  }
  ::chmod(key.c_str(), 0600);
  begin();
  const std::string address = "127.0.0.1:" + std::to_string(server_->port());
  {
    v1::Status s;
    grpc::ClientContext c;
    deadline(&c, 2.0);
    EXPECT_FALSE(stub_->GetStatus(&c, v1::StatusRequest(), &s).ok());  // plain text refused
  }
  std::ifstream in(cert);
  const std::string pem((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  grpc::SslCredentialsOptions options;
  options.pem_root_certs = pem;
  grpc::ChannelArguments args;
  args.SetSslTargetNameOverride("localhost");
  auto tls = v1::Operator::NewStub(
      grpc::CreateCustomChannel(address, grpc::SslCredentials(options), args));
  v1::Status s;
  grpc::ClientContext c;
  deadline(&c);
  const grpc::Status got = tls->GetStatus(&c, v1::StatusRequest(), &s);
  EXPECT_TRUE(got.ok()) << got.error_message();
  EXPECT_EQ(s.mode(), v1::MODE_WAIT_DATA);
  shut();
  std::remove(key.c_str());
  std::remove(cert.c_str());
}

TEST_F(OperatorServerTest, ABindFailureNamesTheAddress) {
  begin();
  AppConfig other = config_;
  other.operator_interface.listen = "127.0.0.1:" + std::to_string(server_->port());
  OperatorLink link;
  std::vector<std::string> lines;
  std::mutex lines_mutex;
  OperatorServer second(
      other, &link,
      [&](LogLevel, const std::string& line) {
        std::lock_guard<std::mutex> lock(lines_mutex);
        lines.push_back(line);
      },
      true, test::fake_mission_factory());
  std::string error;
  EXPECT_FALSE(second.start(&error));
  EXPECT_NE(error.find(other.operator_interface.listen), std::string::npos) << error;
  // gRPC's own account of it goes to the server's log, not stderr.
  {
    std::lock_guard<std::mutex> lock(lines_mutex);
    ASSERT_FALSE(lines.empty());
    EXPECT_EQ(lines[0].rfind("grpc: ", 0), 0u) << lines[0];
    EXPECT_NE(lines[0].find("Address already in use"), std::string::npos) << lines[0];
  }
  other.operator_interface.listen = "not an address";
  OperatorServer third(other, &link, nullptr, true, test::fake_mission_factory());
  EXPECT_FALSE(third.start(&error));
  EXPECT_NE(error.find("not an address"), std::string::npos) << error;
}

}  // namespace
}  // namespace skid

namespace skid {
namespace {

// The operator section's checks (validate(OperatorParams), src/app_config/app_config.cpp).
std::string operator_config_error(const std::string& yaml, AppConfig* out = nullptr) {
  AppConfig c;
  std::string error;
  const bool ok = apply_config_yaml(yaml, &c, &error);
  if (out) *out = c;
  return ok ? "" : error;
}

TEST(OperatorConfig, TheSectionIsReadAndChecked) {
  AppConfig c;
  EXPECT_EQ(operator_config_error("operator: {on_lease_lost: stop, max_points: 10, lease_timeout_s: "
                                  "0.5, require_lease: true, listen: '0.0.0.0:6000'}",
                                  &c),
            "");
  EXPECT_EQ(c.operator_interface.on_lease_lost, LeaseLost::kStop);
  EXPECT_EQ(c.operator_interface.max_points, 10);
  EXPECT_TRUE(c.operator_interface.require_lease);
  EXPECT_EQ(c.operator_interface.listen, "0.0.0.0:6000");
  EXPECT_NE(operator_config_error("operator: {lease_timeout_s: 0}").find("operator.lease_timeout_s"),
            std::string::npos);
  EXPECT_NE(operator_config_error("operator: {max_points: 1}").find("operator.max_points"),
            std::string::npos);
  EXPECT_NE(operator_config_error("operator: {listen: 'localhost'}").find("operator.listen"),
            std::string::npos);
  EXPECT_NE(operator_config_error("operator: {tls_cert_file: /etc/c.pem}").find("operator.tls_key_file"),
            std::string::npos);
  EXPECT_NE(operator_config_error("operator: {on_lease_lost: explode}").find("on_lease_lost"),
            std::string::npos);
}

}  // namespace
}  // namespace skid
