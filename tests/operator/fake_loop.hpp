// A stand-in for skid-nmpcd's real-time loop on the other side of an OperatorLink: takes
// requests, acknowledges them as the loop would (Start of a new mission preempts the running
// one, Pause / Resume / Abort of the running one), retires missions it lets go and publishes a
// snapshot every 10 ms. Tests read what it received; answering can be switched off (a loop that
// hangs). Also used by operator_fake_daemon (the Python client's test).
#pragma once
#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "skid-nmpcd/operator_link.hpp"
#include "skid-nmpcd/operator/operator_server.hpp"

namespace skid::test {

struct Received {
  OperatorCommand command;
  std::string mission_id;  // Start of a new mission: its id; else ""
  Pose mission_start = Pose::Zero();  // Start of a new mission: its reference at t = 0
  std::string by;
};

class FakeLoop {
 public:
  explicit FakeLoop(OperatorLink* link) : link_(link) {
    thread_ = std::thread([this] { run(); });
  }
  ~FakeLoop() { stop(); }

  void stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    thread_.join();
    if (current_) link_->retired.push(current_);
    current_ = nullptr;
  }

  std::atomic<bool> answering{true};
  std::atomic<bool> refuse_starts{false};

  void set_estimate(const Pose& estimate, const Pose& reference) {
    std::lock_guard<std::mutex> lock(mutex_);
    estimate_ = estimate;
    reference_ = reference;
  }

  std::vector<Received> received() {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }

  size_t count(OperatorCommand c) {
    size_t n = 0;
    for (const Received& r : received()) n += r.command == c;
    return n;
  }

 private:
  static void put(const char* s, ShortText* t) {
    t->text.fill('\0');
    std::strncpy(t->text.data(), s, t->text.size() - 1);
  }

  void run() {
    auto next_publish = std::chrono::steady_clock::now();
    while (!stop_) {
      OperatorRequest r;
      while (answering && link_->requests.pop(&r)) handle(r);
      if (std::chrono::steady_clock::now() >= next_publish) {
        publish();
        next_publish += std::chrono::milliseconds(10);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  void handle(const OperatorRequest& r) {
    Received got{r.command, "", Pose::Zero(), r.by.c_str()};
    OperatorAck ack;
    ack.id = r.id;
    ack.accepted = true;
    switch (r.command) {
      case OperatorCommand::kStart:
        if (r.mission) {
          got.mission_id = r.mission->id;
          got.mission_start = r.mission->trajectory->sample(0.0).pose;
        }
        if (refuse_starts) {
          ack.accepted = false;
          ack.detail = "fake loop: refused";
          if (r.mission) link_->retired.push(r.mission);
        } else if (r.mission) {
          if (current_) link_->retired.push(current_);
          current_ = r.mission;
          running_ = current_->id;
          state_ = State::kRun;
          ack.detail = "started";
        } else {
          running_ = "startup";
          state_ = State::kRun;
          ack.detail = "started the start-up mission";
        }
        break;
      case OperatorCommand::kPause:
        if (running_.empty()) {
          ack.accepted = false;
          ack.detail = "no mission";
        } else {
          paused_ = true;
          state_ = State::kDecel;
        }
        break;
      case OperatorCommand::kResume:
        paused_ = false;
        state_ = State::kRun;
        break;
      case OperatorCommand::kAbort:
        if (current_) link_->retired.push(current_);
        current_ = nullptr;
        running_.clear();
        state_ = State::kStop;
        break;
    }
    ack.state = state_;
    link_->acks.push(ack);
    std::lock_guard<std::mutex> lock(mutex_);
    received_.push_back(got);
  }

  void publish() {
    LoopSnapshot& s = link_->snapshot.back();
    s = LoopSnapshot();
    s.sequence = ++sequence_;
    s.time_s = 0.01 * static_cast<double>(sequence_);
    s.state = state_;
    s.reason = "fake";
    s.hold_reason = running_.empty() ? "no mission" : "";
    s.paused = paused_;
    put(running_.c_str(), &s.mission_id);
    s.duration_s = 100.0;
    s.trajectory_time_s = 40.0;
    s.length_m = 20.0;
    s.done_m = 8.0;
    s.has_estimate = true;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      s.estimate = estimate_;
      s.reference = reference_;
    }
    s.covariance = Eigen::Matrix3d::Identity() * 0.01;
    s.plan_size = 3;
    s.cycles = sequence_ * 10;
    s.result_count = 1;
    put("m0", &s.results[0].mission_id);
    s.results[0].outcome = "completed";
    put("daemon", &s.results[0].by);
    link_->snapshot.publish();
  }

  OperatorLink* link_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<Received> received_;
  Pose estimate_ = Pose(1.0, 2.0, 0.0), reference_ = Pose(1.0, 2.0, 0.0);
  // Loop-thread state.
  Mission* current_ = nullptr;
  std::string running_;
  State state_ = State::kWaitData;
  bool paused_ = false;
  long sequence_ = 0;
};

// A factory that prepares nothing: the mission owns the trajectory (no controller). `refuse`:
// the reference is refused as trajectory.feasibility: reject would.
inline MissionFactory fake_mission_factory(std::atomic<bool>* refuse = nullptr) {
  return [refuse](const std::string& id, std::unique_ptr<Trajectory> trajectory,
                  const PlatformStart&, std::string* error,
                  bool* refused) -> std::unique_ptr<Mission> {
    if (refuse && *refuse) {
      *refused = true;
      *error = "reference outside the wheel bounds (trajectory.feasibility: reject)\n  t 1.0 s: right wheel above u_max";
      return nullptr;
    }
    auto m = std::make_unique<Mission>();
    m->id = id;
    m->owned = std::move(trajectory);
    m->trajectory = m->owned.get();
    return m;
  };
}

}  // namespace skid::test
