#include "skid-nmpcd/operator/operator_server.hpp"

#include <grpc/support/log.h>
#include <grpcpp/grpcpp.h>
#include <sodium.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

#include "skid-nmpcd/operator/lease.hpp"
#include "skid-nmpcd/operator/mission_source.hpp"
#include "skid-nmpcd/operator/operator_status.hpp"
#include "skid-nmpcd/operator/secret_file.hpp"
#include "skid/operator/v1/operator.grpc.pb.h"

namespace skid {

namespace {

using Clock = std::chrono::steady_clock;
using grpc::ServerContext;
using grpc::Status;
using grpc::StatusCode;

// How long a command waits for the loop's acknowledgement (the loop takes requests at the start
// of every cycle, 1 ms; a second means it is not running).
constexpr auto kAckTimeout = std::chrono::seconds(1);
// The poller's period: the loop publishes about every 10 ms.
constexpr auto kPollPeriod = std::chrono::milliseconds(5);
// gRPC threads: every Watch holds one; beyond this a new call gets RESOURCE_EXHAUSTED.
constexpr int kMaxThreads = 64;

void copy_text(const std::string& s, ShortText* out) {
  out->text.fill('\0');
  std::memcpy(out->text.data(), s.data(), std::min(s.size(), out->text.size() - 1));
}

// "0.4", "2", "1.25", "nan": numbers in log lines and messages.
std::string short_number(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", s);
  return b;
}

std::string short_text(const ShortText& t) {
  return std::string(t.text.data(), ::strnlen(t.text.data(), t.text.size()));
}

const char* command_name(OperatorCommand c) {
  switch (c) {
    case OperatorCommand::kStart: return "Start";
    case OperatorCommand::kPause: return "Pause";
    case OperatorCommand::kResume: return "Resume";
    case OperatorCommand::kAbort: return "Abort";
  }
  return "?";
}

// The path length, sampled every 10 ms (what the loop's join table measures).
double path_length_m(const Trajectory& trajectory) {
  constexpr double kStep_s = 0.01;
  const double end = trajectory.duration_s();
  double length = 0.0;
  Pose last = trajectory.sample(0.0).pose;
  for (double t = kStep_s; t < end + kStep_s; t += kStep_s) {
    const Pose p = trajectory.sample(std::min(t, end)).pose;
    length += std::hypot(p(0) - last(0), p(1) - last(1));
    last = p;
  }
  return length;
}

// gRPC's own log lines (a failed bind, a failed TLS handshake) go to the server's log instead of
// stderr: gRPC has one process-wide log function, so the running server is its one target.
std::mutex g_grpc_log_mutex;
const std::function<void(LogLevel, const std::string&)>* g_grpc_log = nullptr;

void forward_grpc_log(gpr_log_func_args* args) {
  std::lock_guard<std::mutex> lock(g_grpc_log_mutex);
  const LogLevel level = args->severity == GPR_LOG_SEVERITY_ERROR  ? LogLevel::kWarn
                         : args->severity == GPR_LOG_SEVERITY_INFO ? LogLevel::kInfo
                                                                   : LogLevel::kDebug;
  const std::string line = std::string("grpc: ") + (args->message ? args->message : "");
  if (g_grpc_log && *g_grpc_log) {
    (*g_grpc_log)(level, line);
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
}

struct LoadedMission {
  std::string id;
  // Prepared from rest at LoadMission: what Start hands over for FRAME_MAP; for
  // FRAME_START_RELATIVE the reply's only (Start prepares it again, anchored).
  std::unique_ptr<Mission> mission;
  // The trajectory as loaded (the file is not read again), shared by the missions prepared
  // from it at Start (anchored, for a moving platform).
  std::shared_ptr<const Trajectory> source;
  bool start_relative = false;
};

}  // namespace

struct OperatorServer::Impl final : operator_v1::Operator::Service {
  Impl(const AppConfig& c, OperatorLink* l, LogFn lg, bool allowed, MissionFactory f)
      : config(c), link(l), log(std::move(lg)), missions_allowed(allowed),
        factory(std::move(f)), leases(c.operator_interface.lease_timeout_s),
        latest(std::make_unique<LoopSnapshot>()) {}

  const AppConfig config;
  OperatorLink* const link;
  const LogFn log;
  const bool missions_allowed;
  const MissionFactory factory;

  std::string token;  // empty: no token required
  std::unique_ptr<grpc::Server> server;
  int bound_port = 0;

  // One request in flight to the loop at a time: the requests queue has one producer, the acks
  // queue one consumer.
  std::mutex command_mutex;
  uint64_t next_request_id = 0;

  // Everything below: under state_mutex.
  std::mutex state_mutex;
  std::condition_variable state_changed;  // a new snapshot, or stopping
  LeaseTable leases;
  std::unique_ptr<LoadedMission> loaded;
  std::unique_ptr<LoopSnapshot> latest;  // the newest snapshot (a copy: the loop's is not ours)
  long mission_counter = 0;
  // The heartbeat: a mission started under a lease is watched until the lease lapses.
  std::string watched_lease, watched_mission;
  bool stopping = false;

  std::thread poller;
  std::atomic<bool> poller_stop{false};

  void say(LogLevel level, const std::string& line) const {
    if (log) log(level, line);
  }

  // --- authentication and the lease ------------------------------------------------------
  Status check_token(ServerContext* context) const {
    if (token.empty()) return Status::OK;
    const auto& metadata = context->client_metadata();
    const auto it = metadata.find("authorization");
    const std::string expected = "Bearer " + token;
    if (it == metadata.end())
      return Status(StatusCode::UNAUTHENTICATED,
                    "this daemon needs a token (operator.token_file): send metadata "
                    "'authorization: Bearer <token>'");
    const std::string got(it->second.data(), it->second.size());
    if (got.size() != expected.size() ||
        sodium_memcmp(got.data(), expected.data(), expected.size()) != 0)
      return Status(StatusCode::UNAUTHENTICATED, "the token does not match operator.token_file's");
    return Status::OK;
  }

  // A state-changing call: with a lease id it must be the held lease; without one it is a
  // one-shot call, allowed only while nobody holds the lease and require_lease is off.
  // Under state_mutex.
  Status check_lease(const std::string& lease_id, Clock::time_point now) const {
    if (!lease_id.empty()) {
      if (leases.current(lease_id, now)) return Status::OK;
      if (leases.held(now))
        return Status(StatusCode::PERMISSION_DENIED,
                      "lease '" + lease_id + "' is not the held one (held by '" +
                          leases.holder(now) + "')");
      return Status(StatusCode::PERMISSION_DENIED,
                    "lease '" + lease_id + "' is not held (lapsed, released or never given): "
                    "acquire a new one");
    }
    if (leases.held(now))
      return Status(StatusCode::PERMISSION_DENIED,
                    "the lease is held by '" + leases.holder(now) +
                        "': only its holder commands (give its lease_id, or take it over)");
    if (config.operator_interface.require_lease)
      return Status(StatusCode::PERMISSION_DENIED,
                    "operator.require_lease is on: acquire a lease and give its lease_id");
    return Status::OK;
  }

  // Who a command is by, for the mission's result. Under state_mutex.
  std::string who(const std::string& lease_id, ServerContext* context, Clock::time_point now) const {
    if (!lease_id.empty()) return leases.holder(now);
    return "one-shot " + context->peer();
  }

  // --- the loop ------------------------------------------------------------------------
  enum class Outcome { kAccepted, kRefused, kNoAnswer, kQueueFull };
  struct Answer {
    Outcome outcome = Outcome::kNoAnswer;
    OperatorAck ack;
  };

  // Pushes one request and waits up to kAckTimeout for its acknowledgement; acknowledgements of
  // earlier requests that timed out are dropped on the way. kQueueFull: `mission` stays the
  // caller's; otherwise it is the loop's.
  Answer send(OperatorCommand command, Mission* mission, const std::string& by,
              Mission* moving = nullptr) {
    std::lock_guard<std::mutex> lock(command_mutex);
    OperatorRequest request;
    request.id = ++next_request_id;
    request.command = command;
    request.mission = mission;
    request.moving = moving;
    copy_text(by, &request.by);
    Answer answer;
    if (!link->requests.push(request)) {
      answer.outcome = Outcome::kQueueFull;
      return answer;
    }
    const auto deadline = Clock::now() + kAckTimeout;
    while (Clock::now() < deadline) {
      OperatorAck ack;
      while (link->acks.pop(&ack)) {
        if (ack.id != request.id) continue;  // a late answer to an earlier request
        answer.outcome = ack.accepted ? Outcome::kAccepted : Outcome::kRefused;
        answer.ack = ack;
        return answer;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return answer;
  }

  Status status_of(const Answer& a, OperatorCommand command) const {
    switch (a.outcome) {
      case Outcome::kAccepted: return Status::OK;
      case Outcome::kRefused:
        return Status(StatusCode::FAILED_PRECONDITION,
                      std::string(command_name(command)) + " refused by the loop: " +
                          (a.ack.detail ? a.ack.detail : ""));
      case Outcome::kNoAnswer:
        return Status(StatusCode::UNAVAILABLE,
                      std::string(command_name(command)) +
                          ": the control loop did not answer within 1 s (is it running?)");
      case Outcome::kQueueFull:
        return Status(StatusCode::UNAVAILABLE,
                      std::string(command_name(command)) +
                          ": the control loop's request queue is full (it is not taking requests)");
    }
    return Status(StatusCode::INTERNAL, "unknown outcome");
  }

  void fill_reply(const Answer& a, const std::string& mission_id, operator_v1::CommandReply* reply) {
    reply->set_mission_id(mission_id);
    reply->set_mode(mode_of(a.ack.state));
    reply->set_detail(a.ack.detail ? a.ack.detail : "");
  }

  std::string current_mission_id() {
    std::lock_guard<std::mutex> lock(state_mutex);
    return short_text(latest->mission_id);
  }

  // --- the poller: snapshots, retired missions, the heartbeat ---------------------------
  void poll() {
    while (!poller_stop.load()) {
      if (link->snapshot.update()) {
        std::lock_guard<std::mutex> lock(state_mutex);
        *latest = link->snapshot.front();
        state_changed.notify_all();
      }
      free_retired();
      check_heartbeat();
      std::this_thread::sleep_for(kPollPeriod);
    }
  }

  void free_retired() {
    Mission* m = nullptr;
    while (link->retired.pop(&m)) delete m;
  }

  void check_heartbeat() {
    std::string lease, mission;
    bool running = false;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      if (watched_lease.empty() || leases.current(watched_lease, Clock::now())) return;
      lease.swap(watched_lease);
      mission.swap(watched_mission);
      // An empty watched id: the start-up mission (its id is the loop's).
      const std::string now_running = short_text(latest->mission_id);
      running = !now_running.empty() && (mission.empty() || now_running == mission) &&
                latest->state != State::kFinished;
      if (mission.empty()) mission = now_running;
    }
    const LeaseLost action = config.operator_interface.on_lease_lost;
    if (!running || action == LeaseLost::kContinue) {
      say(LogLevel::kWarn, "operator lease lapsed (no KeepAlive for " +
                               short_number(leases.timeout_s()) + " s) during mission '" + mission +
                               "': " + (running ? "it continues (operator.on_lease_lost: continue)"
                                                : "it is no longer running, nothing to do"));
      return;
    }
    const OperatorCommand command =
        action == LeaseLost::kPause ? OperatorCommand::kPause : OperatorCommand::kAbort;
    const Answer a = send(command, nullptr, "daemon: lease lapsed");
    say(LogLevel::kWarn,
        "operator lease lapsed (no KeepAlive for " + short_number(leases.timeout_s()) +
            " s) during mission '" + mission + "': " + command_name(command) +
            " (operator.on_lease_lost: " + (action == LeaseLost::kPause ? "pause" : "stop") +
            "): " +
            (a.outcome == Outcome::kAccepted
                 ? "accepted"
                 : status_of(a, command).error_message()));
  }

  // --- missions --------------------------------------------------------------------------
  // The request's trajectory, unprepared.
  Status trajectory_of(const operator_v1::LoadMissionRequest& request,
                       std::unique_ptr<Trajectory>* trajectory) {
    std::string error;
    try {
      *trajectory = trajectory_of_request(request, config.trajectory.cruise_speed_mps, &error);
    } catch (const std::exception& e) {  // a builder's invalid_argument, bad_alloc: this call only
      error = e.what();
    }
    return *trajectory ? Status::OK : Status(StatusCode::INVALID_ARGUMENT, error);
  }

  // The prepared mission of a trajectory (the factory: prepare_reference, make_mission).
  Status prepare(const std::string& id, std::unique_ptr<Trajectory> trajectory,
                 std::unique_ptr<Mission>* mission, const PlatformStart& start = PlatformStart{}) {
    std::string error;
    try {
      bool refused = false;
      *mission = factory(id, std::move(trajectory), start, &error, &refused);
      if (!*mission)
        return Status(refused ? StatusCode::INVALID_ARGUMENT : StatusCode::INTERNAL,
                      "mission '" + id + "': " + error);
    } catch (const std::exception& e) {
      return Status(StatusCode::INTERNAL, "mission '" + id + "': " + e.what());
    }
    return Status::OK;
  }

  Status LoadMission(ServerContext* context, const operator_v1::LoadMissionRequest* request,
                     operator_v1::LoadMissionReply* reply) override {
    if (Status s = check_token(context); !s.ok()) return s;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      if (Status s = check_lease(request->lease_id(), Clock::now()); !s.ok()) return s;
    }
    if (!missions_allowed)
      return Status(StatusCode::FAILED_PRECONDITION,
                    "missions cannot be loaded under solver.threading: async (the solver thread "
                    "has the start-up mission's controller); use solver.threading: sync");
    if (request->source_case() == operator_v1::LoadMissionRequest::kPoints) {
      const std::string bad = check_points(request->points(), config.operator_interface.max_points);
      if (!bad.empty()) return Status(StatusCode::INVALID_ARGUMENT, bad);
    }
    if (const std::string bad = check_direction(request->direction(), config.ocp.direction);
        !bad.empty())
      return Status(StatusCode::INVALID_ARGUMENT, bad);
    if (request->frame() != operator_v1::FRAME_MAP &&
        request->frame() != operator_v1::FRAME_START_RELATIVE)
      return Status(StatusCode::INVALID_ARGUMENT,
                    "frame " + std::to_string(static_cast<int>(request->frame())) +
                        " is not a Frame (FRAME_MAP or FRAME_START_RELATIVE)");
    std::string id = request->mission_id();
    if (id.size() >= sizeof(ShortText::text))
      return Status(StatusCode::INVALID_ARGUMENT,
                    "mission_id: at most " + std::to_string(sizeof(ShortText::text) - 1) +
                        " bytes, got " + std::to_string(id.size()));
    if (id.empty()) {
      std::lock_guard<std::mutex> lock(state_mutex);
      id = "mission-" + std::to_string(++mission_counter);
    }
    // Prepared here even when start-relative: the report and the duration do not depend on
    // where the mission starts (a rigid move changes no wheel speed); Start prepares it again,
    // anchored at the estimate then.
    auto next = std::make_unique<LoadedMission>();
    next->id = id;
    next->start_relative = request->frame() == operator_v1::FRAME_START_RELATIVE;
    std::unique_ptr<Trajectory> trajectory;
    if (Status s = trajectory_of(*request, &trajectory); !s.ok()) return s;
    next->source = std::move(trajectory);
    if (Status s = prepare(id, shared_view(next->source), &next->mission); !s.ok()) return s;
    const ReferencePrep& prep = next->mission->prep;
    reply->set_mission_id(id);
    reply->set_duration_s(next->mission->trajectory->duration_s());
    reply->set_length_m(path_length_m(*next->mission->trajectory));
    reply->mutable_feasibility()->set_feasible(prep.feasibility.feasible());
    reply->mutable_feasibility()->set_outside_share(prep.feasibility.outside_share);
    reply->mutable_feasibility()->set_report(reference_prep_text(prep, ""));
    std::unique_ptr<LoadedMission> replaced;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      // The lease may have changed while the mission was prepared.
      if (Status s = check_lease(request->lease_id(), Clock::now()); !s.ok()) return s;
      replaced = std::move(loaded);
      loaded = std::move(next);
    }
    say(LogLevel::kInfo, "operator: loaded mission '" + id + "' (" +
                             short_number(reply->duration_s()) + " s, " +
                             short_number(reply->length_m()) + " m)" +
                             (replaced ? ", replacing '" + replaced->id + "'" : std::string()));
    return Status::OK;
  }

  Status Start(ServerContext* context, const operator_v1::StartRequest* request,
               operator_v1::CommandReply* reply) override {
    if (Status s = check_token(context); !s.ok()) return s;
    std::unique_ptr<LoadedMission> mission;
    std::string by;
    Pose anchor = Pose::Zero();
    bool has_estimate = false;
    bool in_run = false;
    WheelSpeeds measured = WheelSpeeds::Zero();
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      const auto now = Clock::now();
      if (Status s = check_lease(request->lease_id(), now); !s.ok()) return s;
      if (!request->mission_id().empty() && (!loaded || loaded->id != request->mission_id()))
        return Status(StatusCode::FAILED_PRECONDITION,
                      "mission '" + request->mission_id() + "' is not loaded" +
                          (loaded ? " (the loaded one is '" + loaded->id + "')" : std::string()));
      mission = std::move(loaded);
      by = who(request->lease_id(), context, now);
      has_estimate = latest->has_estimate;
      anchor = latest->estimate;
      in_run = latest->state == State::kRun;
      measured = latest->measured;
    }
    const double moving_mps = in_run ? std::abs(Model(config.platform).twist(measured)(0)) : 0.0;
    const auto source = [&]() {
      return mission->start_relative ? anchor_trajectory(shared_view(mission->source), anchor)
                                     : shared_view(mission->source);
    };
    if (mission && mission->start_relative) {
      if (!has_estimate) {
        restore(std::move(mission));
        return Status(StatusCode::FAILED_PRECONDITION,
                      "a start-relative mission starts where the platform is, and the daemon has "
                      "no estimate yet (no pose received)");
      }
      // Prepared again, anchored: the ramps and the start gate see where it really starts.
      std::unique_ptr<Mission> anchored;
      if (Status s = prepare(mission->id, source(), &anchored); !s.ok())
        return s;  // the loaded mission is used up: load it again
      mission->mission = std::move(anchored);
    }
    // The platform moves: the same mission prepared from its speed too, so that a reference that
    // starts at speed can be spliced in (the loop keeps one of the two; docs/operator.md,
    // "Lifecycle").
    std::unique_ptr<Mission> moving;
    if (mission && moving_mps > 0.0) {
      if (Status s = prepare(mission->id, source(), &moving, PlatformStart{moving_mps}); !s.ok())
        moving.reset();  // the splice's candidate only: the mission from rest still starts
    }
    const std::string id = mission ? mission->id : current_mission_id();
    Mission* handed = mission ? mission->mission.release() : nullptr;
    Mission* handed_moving = moving.release();
    const Answer a = send(OperatorCommand::kStart, handed, by, handed_moving);
    if (a.outcome == Outcome::kQueueFull) {  // never reached the loop
      delete handed;
      delete handed_moving;
    }
    say(LogLevel::kInfo, "operator: Start of " +
                             (mission ? "mission '" + id + "'" : std::string("the start-up mission")) +
                             " by " + by + ": " +
                             (a.outcome == Outcome::kAccepted ? std::string("accepted")
                                                              : status_of(a, OperatorCommand::kStart).error_message()));
    if (a.outcome != Outcome::kAccepted) return status_of(a, OperatorCommand::kStart);
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      // A mission started under a lease is watched (the heartbeat); a one-shot one is not.
      watched_lease = request->lease_id();
      watched_mission = mission ? id : std::string();
    }
    fill_reply(a, id, reply);
    return Status::OK;
  }

  // A start that failed before the loop saw it: the mission stays loaded (unless another was
  // loaded meanwhile).
  void restore(std::unique_ptr<LoadedMission> mission) {
    std::lock_guard<std::mutex> lock(state_mutex);
    if (!loaded) loaded = std::move(mission);
  }

  Status command(ServerContext* context, const std::string& lease_id, OperatorCommand c,
                 operator_v1::CommandReply* reply) {
    if (Status s = check_token(context); !s.ok()) return s;
    std::string by;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      const auto now = Clock::now();
      if (Status s = check_lease(lease_id, now); !s.ok()) return s;
      by = who(lease_id, context, now);
    }
    const Answer a = send(c, nullptr, by);
    say(LogLevel::kInfo, std::string("operator: ") + command_name(c) + " by " + by + ": " +
                             (a.outcome == Outcome::kAccepted ? std::string("accepted")
                                                              : status_of(a, c).error_message()));
    if (a.outcome != Outcome::kAccepted) return status_of(a, c);
    fill_reply(a, current_mission_id(), reply);
    return Status::OK;
  }

  Status Pause(ServerContext* context, const operator_v1::CommandRequest* request,
               operator_v1::CommandReply* reply) override {
    return command(context, request->lease_id(), OperatorCommand::kPause, reply);
  }
  Status Resume(ServerContext* context, const operator_v1::CommandRequest* request,
                operator_v1::CommandReply* reply) override {
    return command(context, request->lease_id(), OperatorCommand::kResume, reply);
  }
  Status Abort(ServerContext* context, const operator_v1::CommandRequest* request,
               operator_v1::CommandReply* reply) override {
    return command(context, request->lease_id(), OperatorCommand::kAbort, reply);
  }

  // --- status ----------------------------------------------------------------------------
  void status_now(operator_v1::Status* status) {
    std::lock_guard<std::mutex> lock(state_mutex);
    const auto now = Clock::now();
    InterfaceState interface;
    interface.loaded_mission_id = loaded ? loaded->id : std::string();
    interface.lease_held = leases.held(now);
    interface.lease_holder = leases.holder(now);
    interface.lease_expires_in_s = leases.expires_in_s(now);
    fill_status(*latest, interface, status);
  }

  Status GetStatus(ServerContext* context, const operator_v1::StatusRequest*,
                   operator_v1::Status* status) override {
    if (Status s = check_token(context); !s.ok()) return s;
    status_now(status);
    return Status::OK;
  }

  Status Watch(ServerContext* context, const operator_v1::WatchRequest* request,
               grpc::ServerWriter<operator_v1::Status>* writer) override {
    if (Status s = check_token(context); !s.ok()) return s;
    const double rate = request->rate_hz();
    if (!(rate >= 1.0 && rate <= 50.0))
      return Status(StatusCode::INVALID_ARGUMENT,
                    "rate_hz must be in [1, 50], got " + short_number(rate));
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
    auto next = Clock::now();
    operator_v1::Status status;
    while (!context->IsCancelled()) {
      status_now(&status);
      // Blocks only this stream's thread when the client reads slowly.
      if (!writer->Write(status)) break;
      next += period;
      const auto now = Clock::now();
      if (next < now) next = now;  // a slow client: no burst to catch up
      std::unique_lock<std::mutex> lock(state_mutex);
      if (state_changed.wait_until(lock, next, [&] { return stopping; })) break;
    }
    return Status::OK;
  }

  // --- lease -----------------------------------------------------------------------------
  Status AcquireLease(ServerContext* context, const operator_v1::AcquireLeaseRequest* request,
                      operator_v1::LeaseReply* reply) override {
    if (Status s = check_token(context); !s.ok()) return s;
    const std::string client = request->client().empty() ? context->peer() : request->client();
    std::string id, previous;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      const auto now = Clock::now();
      previous = leases.holder(now);
      const bool taking = leases.held(now) && request->take_over();
      if (!leases.acquire(client, request->take_over(), now, &id))
        return Status(StatusCode::FAILED_PRECONDITION,
                      "the lease is held by '" + previous + "' (expires in " +
                          short_number(leases.expires_in_s(now)) + " s): wait, or take_over");
      // A take-over takes the running mission's heartbeat with it.
      if (taking && !watched_lease.empty()) watched_lease = id;
      if (!taking) previous.clear();
    }
    reply->set_lease_id(id);
    reply->set_timeout_s(leases.timeout_s());
    reply->set_holder(client);
    say(previous.empty() ? LogLevel::kInfo : LogLevel::kWarn,
        "operator: lease acquired by '" + client + "'" +
            (previous.empty() ? std::string() : " (taken over from '" + previous + "')"));
    return Status::OK;
  }

  Status KeepAlive(ServerContext* context, const operator_v1::LeaseRequest* request,
                   operator_v1::LeaseReply* reply) override {
    if (Status s = check_token(context); !s.ok()) return s;
    std::lock_guard<std::mutex> lock(state_mutex);
    const auto now = Clock::now();
    if (!leases.keep_alive(request->lease_id(), now))
      return Status(StatusCode::PERMISSION_DENIED,
                    "lease '" + request->lease_id() + "' is not held (lapsed, released or taken "
                    "over): acquire a new one");
    reply->set_lease_id(request->lease_id());
    reply->set_timeout_s(leases.timeout_s());
    reply->set_holder(leases.holder(now));
    return Status::OK;
  }

  Status ReleaseLease(ServerContext* context, const operator_v1::LeaseRequest* request,
                      operator_v1::LeaseReply* reply) override {
    if (Status s = check_token(context); !s.ok()) return s;
    std::string holder;
    bool unwatched = false;
    {
      std::lock_guard<std::mutex> lock(state_mutex);
      const auto now = Clock::now();
      holder = leases.holder(now);
      if (!leases.release(request->lease_id(), now))
        return Status(StatusCode::PERMISSION_DENIED,
                      "lease '" + request->lease_id() + "' is not held: nothing to release");
      // Released on purpose: the mission runs on without a heartbeat (docs/operator.md).
      unwatched = watched_lease == request->lease_id();
      if (unwatched) watched_lease.clear(), watched_mission.clear();
    }
    reply->set_lease_id(request->lease_id());
    reply->set_timeout_s(leases.timeout_s());
    say(LogLevel::kInfo, "operator: lease released by '" + holder + "'" +
                             (unwatched ? " (the running mission goes on without a heartbeat)"
                                        : std::string()));
    return Status::OK;
  }
};

OperatorServer::OperatorServer(const AppConfig& config, OperatorLink* link, LogFn log,
                               bool missions_allowed, MissionFactory factory)
    : impl_(std::make_unique<Impl>(config, link, std::move(log), missions_allowed,
                                   std::move(factory))) {}

OperatorServer::~OperatorServer() { stop(); }

int OperatorServer::port() const { return impl_->bound_port; }

bool OperatorServer::start(std::string* error) {
  Impl& m = *impl_;
  if (m.server) return true;
  const OperatorParams& p = m.config.operator_interface;
  if (!p.enabled) {  // operator.enabled: false: no server, the start-up mission only
    m.say(LogLevel::kInfo, "operator interface off (operator.enabled: false)");
    return true;
  }
  if (!p.token_file.empty()) {
    std::string text;
    if (!read_credential_file("operator.token_file", p.token_file, FileSecrecy::kSecret, &text, error))
      return false;
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    if (text.empty() || text.find_first_of("\r\n") != std::string::npos) {
      *error = "operator.token_file: must hold one line (the token), got '" + p.token_file + "'";
      return false;
    }
    m.token = text;
  }
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  if (!p.tls_cert_file.empty() || !p.tls_key_file.empty()) {
    if (p.tls_cert_file.empty() || p.tls_key_file.empty()) {
      *error = "operator.tls_cert_file and operator.tls_key_file: give both or neither";
      return false;
    }
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    if (!read_credential_file("operator.tls_key_file", p.tls_key_file, FileSecrecy::kSecret,
                              &pair.private_key, error) ||
        !read_credential_file("operator.tls_cert_file", p.tls_cert_file, FileSecrecy::kPublic,
                              &pair.cert_chain, error))
      return false;
    grpc::SslServerCredentialsOptions options;
    options.pem_key_cert_pairs.push_back(pair);
    credentials = grpc::SslServerCredentials(options);
  }
  {
    std::lock_guard<std::mutex> lock(g_grpc_log_mutex);
    g_grpc_log = &m.log;
  }
  gpr_set_log_function(forward_grpc_log);
  grpc::ServerBuilder builder;
  // No SO_REUSEPORT (gRPC's default on Linux): a second daemon on the same port is a bind
  // failure, not two servers sharing the callers.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(p.listen, credentials, &m.bound_port);
  builder.RegisterService(&m);
  // Inline points: max_points of them, ~40 bytes each, and room for the rest of the request.
  builder.SetMaxReceiveMessageSize(
      static_cast<int>(std::min<long long>(static_cast<long long>(p.max_points) * 64 + (1 << 20),
                                           1LL << 30)));
  grpc::ResourceQuota quota("skid-nmpcd operator");
  quota.SetMaxThreads(kMaxThreads);
  builder.SetResourceQuota(quota);
  m.server = builder.BuildAndStart();
  if (!m.server || m.bound_port == 0) {
    if (m.server) m.server->Shutdown();
    m.server.reset();
    m.bound_port = 0;
    {
      std::lock_guard<std::mutex> lock(g_grpc_log_mutex);
      if (g_grpc_log == &m.log) g_grpc_log = nullptr;
    }
    *error = "operator.listen: cannot listen on '" + p.listen +
             "' (in use, not an address of this machine, or not HOST:PORT)";
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(m.state_mutex);
    m.stopping = false;
  }
  m.poller_stop = false;
  m.poller = std::thread([&m] { m.poll(); });
  m.say(LogLevel::kInfo, "operator interface on " + p.listen + " (port " +
                             std::to_string(m.bound_port) + (m.token.empty() ? "" : ", token") +
                             (p.tls_cert_file.empty() ? ", no TLS" : ", TLS") + ")");
  return true;
}

void OperatorServer::stop() {
  Impl& m = *impl_;
  if (m.server) {
    {
      std::lock_guard<std::mutex> lock(m.state_mutex);
      m.stopping = true;
    }
    m.state_changed.notify_all();
    // Watch streams see `stopping` at once; a call still running after 1 s is cancelled.
    m.server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
    m.server->Wait();
    m.server.reset();
  }
  if (m.poller.joinable()) {
    m.poller_stop = true;
    m.poller.join();
  }
  m.free_retired();
  {
    std::lock_guard<std::mutex> lock(g_grpc_log_mutex);
    if (g_grpc_log == &m.log) g_grpc_log = nullptr;
  }
  std::lock_guard<std::mutex> lock(m.state_mutex);
  m.loaded.reset();
  m.bound_port = 0;
}

}  // namespace skid
