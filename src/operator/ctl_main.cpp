// skid-nmpcctl: commands skid-nmpcd over its gRPC operator interface (docs/operator.md,
// "skid-nmpcctl"): load a mission, start / pause / resume / abort it, read or watch the status,
// hold a lease. One call per run; a state-changing command without --lease is a one-shot call.
#include <grpcpp/grpcpp.h>
#include <google/protobuf/util/json_util.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "skid/operator/v1/operator.grpc.pb.h"
#include "skid_version.hpp"
#include "tool_cli.hpp"

namespace {

namespace v1 = ::skid::operator_::v1;
constexpr const char* kTool = "skid-nmpcctl";
constexpr int kExitOk = 0;
constexpr int kExitUnavailable = 69;  // EX_UNAVAILABLE: the daemon cannot be reached or did not answer
constexpr int kExitTempFail = 75;     // EX_TEMPFAIL: refused in the daemon's present state
constexpr int kExitNoPerm = 77;       // EX_NOPERM: lease or token

int exit_code_of(const grpc::Status& s) {
  switch (s.error_code()) {
    case grpc::StatusCode::OK: return kExitOk;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED: return kExitUnavailable;
    case grpc::StatusCode::INVALID_ARGUMENT: return skid::kExitDataErr;
    case grpc::StatusCode::PERMISSION_DENIED:
    case grpc::StatusCode::UNAUTHENTICATED: return kExitNoPerm;
    case grpc::StatusCode::FAILED_PRECONDITION: return kExitTempFail;
    default: return skid::kExitSoftware;
  }
}

const char* code_name(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::UNAVAILABLE: return "UNAVAILABLE";
    case grpc::StatusCode::DEADLINE_EXCEEDED: return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::INVALID_ARGUMENT: return "INVALID_ARGUMENT";
    case grpc::StatusCode::PERMISSION_DENIED: return "PERMISSION_DENIED";
    case grpc::StatusCode::UNAUTHENTICATED: return "UNAUTHENTICATED";
    case grpc::StatusCode::FAILED_PRECONDITION: return "FAILED_PRECONDITION";
    default: return "error";
  }
}

int fail(const char* what, const std::string& address, const grpc::Status& s) {
  skid::report(kTool, "%s at %s: %s (%s)", what, address.c_str(), s.error_message().c_str(),
               code_name(s.error_code()));
  return exit_code_of(s);
}

// One Status as a JSON object (proto field names; mode without its MODE_ prefix).
nlohmann::json status_json(const v1::Status& status) {
  std::string text;
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(status, &text, options);
  nlohmann::json j = nlohmann::json::parse(text);
  j["mode"] = v1::Mode_Name(status.mode()).substr(5);
  return j;
}

// A local CSV trajectory (`t,x,y[,alpha]` or `x,y[,alpha]`, docs/references.md) as points.
// False and *error naming the line.
bool read_points(const std::string& path, v1::Points* points, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot be read (for a file on the daemon's machine give --path)";
    return false;
  }
  std::string line, header;
  int number = 0;
  size_t columns = 0;
  bool timed = false, alpha = false;
  while (std::getline(in, line)) {
    ++number;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::string compact;
    for (char c : line)
      if (c != ' ' && c != '\t') compact += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (columns == 0) {
      if (compact == "t,x,y" || compact == "t,x,y,alpha" || compact == "x,y" || compact == "x,y,alpha") {
        timed = compact[0] == 't';
        alpha = compact.find("alpha") != std::string::npos;
        columns = static_cast<size_t>(std::count(compact.begin(), compact.end(), ',')) + 1;
        continue;
      }
      *error = path + ":" + std::to_string(number) +
               ": expected a CSV header 't,x,y', 't,x,y,alpha', 'x,y' or 'x,y,alpha' (other "
               "formats: load the file on the daemon's side with --path)";
      return false;
    }
    std::vector<double> v;
    std::stringstream cells(compact);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      try {
        size_t used = 0;
        v.push_back(std::stod(cell, &used));
        if (used != cell.size()) throw std::invalid_argument(cell);
      } catch (const std::exception&) {
        *error = path + ":" + std::to_string(number) + ": '" + cell + "' is not a number";
        return false;
      }
    }
    if (v.size() != columns) {
      *error = path + ":" + std::to_string(number) + ": expected " + std::to_string(columns) +
               " columns, got " + std::to_string(v.size());
      return false;
    }
    v1::Point* p = points->add_point();
    size_t c = 0;
    if (timed) p->set_t_s(v[c++]);
    p->set_x_m(v[c++]);
    p->set_y_m(v[c++]);
    if (alpha) p->set_alpha_rad(v[c]);
  }
  if (columns == 0) {
    *error = path + ": no header and no data";
    return false;
  }
  points->set_timed(timed);
  return true;
}

std::string read_token(const std::string& path, std::string* error) {
  std::ifstream in(path);
  std::string token;
  if (!in || !std::getline(in, token)) {
    *error = "--token-file " + path + ": cannot be read";
    return "";
  }
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.empty()) *error = "--token-file " + path + ": empty";
  return token;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-nmpcctl: command skid-nmpcd over its gRPC operator interface"};
  skid::add_version_flag(app, kTool);
  app.require_subcommand(1);
  std::string address = "127.0.0.1:50051", token_file, tls_ca_file, lease_id;
  double timeout_s = 5.0;
  app.add_option("--address", address, "the daemon's operator.listen (HOST:PORT)")->capture_default_str();
  app.add_option("--token-file", token_file, "send this file's token (operator.token_file)");
  app.add_option("--tls-ca", tls_ca_file,
                 "connect with TLS, trusting this CA certificate (PEM; operator.tls_cert_file's issuer)");
  app.add_option("--timeout-s", timeout_s, "how long a call may take (LoadMission: 10 x this)")
      ->check(skid::bounded(0.1, 3600.0))
      ->capture_default_str();
  const auto add_lease = [&](CLI::App* sub) {
    sub->add_option("--lease", lease_id,
                    "the held lease (lease acquire); without it the command is a one-shot call, "
                    "allowed only while nobody holds the lease");
  };

  auto* load = app.add_subcommand("load", "load a mission (it starts with 'start')");
  std::string file, frame = "map", mission_id;
  bool daemon_path = false;
  double speed = 0.0;
  load->add_option("FILE", file, "trajectory: a local CSV file sent as points, or with --path a "
                                 "file on the daemon's machine (CSV or TUM)")->required();
  load->add_flag("--path", daemon_path, "FILE is a path on the daemon's machine, read there");
  load->add_option("--speed", speed, "a speed limit [m/s] (0: the reference's own)")
      ->check(skid::bounded(0.0, 100.0));
  load->add_option("--frame", frame, "map, or start_relative (anchored where the platform is at start)")
      ->check(CLI::IsMember({"map", "start_relative"}))
      ->capture_default_str();
  load->add_option("--id", mission_id, "the mission's id (default: the daemon names it)");
  add_lease(load);
  auto* start = app.add_subcommand("start", "start the loaded mission (or the start-up mission)");
  start->add_option("--id", mission_id, "the loaded mission's id (refused if another is loaded)");
  add_lease(start);
  auto* pause = app.add_subcommand("pause", "controlled stop; the trajectory clock waits");
  add_lease(pause);
  auto* resume = app.add_subcommand("resume", "rejoin the paused mission");
  add_lease(resume);
  auto* abort = app.add_subcommand("abort", "stop and clear the mission");
  add_lease(abort);
  auto* status = app.add_subcommand("status", "print the daemon's status");
  bool json = false;
  status->add_flag("--json", json, "one JSON object (every Status field)");
  auto* watch = app.add_subcommand("watch", "print the status as JSON lines until interrupted");
  double rate_hz = 10.0;
  long count = 0;
  watch->add_option("--rate", rate_hz, "statuses per second")->check(skid::bounded(1.0, 50.0))
      ->capture_default_str();
  watch->add_option("--count", count, "stop after this many (0: never)")->check(CLI::Range(0L, 1000000000L));
  auto* lease = app.add_subcommand("lease", "the operator lease: acquire, keepalive, release");
  lease->require_subcommand(1);
  auto* acquire = lease->add_subcommand("acquire", "acquire the lease; prints its id");
  std::string client = "skid-nmpcctl";
  bool take_over = false;
  acquire->add_option("--client", client, "a name for logs and results")->capture_default_str();
  acquire->add_flag("--take-over", take_over, "take it from the client holding it");
  auto* keepalive = lease->add_subcommand("keepalive", "extend the lease once");
  keepalive->add_option("LEASE_ID", lease_id, "the lease")->required();
  auto* release = lease->add_subcommand("release", "release the lease");
  release->add_option("LEASE_ID", lease_id, "the lease")->required();

  app.footer(std::string("Commands (each has --help):\n"
                         "  load FILE [--path] [--speed V] [--frame map|start_relative] [--id ID] [--lease L]\n"
                         "  start [--id ID] [--lease L]\n"
                         "  pause | resume | abort [--lease L]\n"
                         "  status [--json]\n"
                         "  watch [--rate HZ] [--count N]\n"
                         "  lease acquire [--client NAME] [--take-over] | keepalive LEASE_ID | release LEASE_ID\n"
                         "A command without --lease is a one-shot call (docs/operator.md).\n\n") +
             skid::help_footer(
      {{0, "done"},
       {skid::kExitUsage, "bad flags or arguments"},
       {skid::kExitDataErr, "the daemon refused the data (INVALID_ARGUMENT: the point and the rule)"},
       {skid::kExitNoInput, "a local file (FILE, --token-file, --tls-ca) cannot be read"},
       {kExitUnavailable, "the daemon is unreachable, or its control loop did not answer"},
       {skid::kExitSoftware, "any other error of the daemon"},
       {kExitTempFail, "refused in the daemon's present state (FAILED_PRECONDITION)"},
       {kExitNoPerm, "no permission: the lease is another's, or the token is wrong"}},
      "none (flags only); the daemon's operator section: docs/operator.md"));
  if (const int rc = skid::parse_flags(app, kTool, argc, argv); rc >= 0) return rc;

  std::string token, error;
  if (!token_file.empty()) {
    token = read_token(token_file, &error);
    if (token.empty()) {
      skid::report(kTool, "%s", error.c_str());
      return skid::kExitNoInput;
    }
  }
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!tls_ca_file.empty()) {
    std::ifstream in(tls_ca_file);
    std::stringstream pem;
    pem << in.rdbuf();
    if (!in || pem.str().empty()) {
      skid::report(kTool, "--tls-ca %s: cannot be read", tls_ca_file.c_str());
      return skid::kExitNoInput;
    }
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = pem.str();
    credentials = grpc::SslCredentials(options);
  }
  const auto channel = grpc::CreateChannel(address, credentials);
  const auto stub = v1::Operator::NewStub(channel);
  const auto context_for = [&](grpc::ClientContext* c, double seconds) {
    c->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(static_cast<long>(seconds * 1000.0)));
    if (!token.empty()) c->AddMetadata("authorization", "Bearer " + token);
  };
  const auto print_command = [](const v1::CommandReply& r) {
    std::printf("mission %s, mode %s%s%s\n", r.mission_id().empty() ? "(none)" : r.mission_id().c_str(),
                v1::Mode_Name(r.mode()).substr(5).c_str(), r.detail().empty() ? "" : ": ",
                r.detail().c_str());
    return kExitOk;
  };

  grpc::ClientContext context;
  if (*load) {
    v1::LoadMissionRequest request;
    request.set_mission_id(mission_id);
    request.set_frame(frame == "map" ? v1::FRAME_MAP : v1::FRAME_START_RELATIVE);
    request.set_max_speed_mps(speed);
    request.set_lease_id(lease_id);
    if (daemon_path) {
      request.set_file(file);
    } else if (!read_points(file, request.mutable_points(), &error)) {
      skid::report(kTool, "%s", error.c_str());
      return std::ifstream(file) ? skid::kExitDataErr : skid::kExitNoInput;
    }
    v1::LoadMissionReply reply;
    context_for(&context, 10.0 * timeout_s);
    const grpc::Status s = stub->LoadMission(&context, request, &reply);
    if (!s.ok()) return fail("LoadMission", address, s);
    std::printf("loaded mission %s: %.2f s, %.2f m, %s\n", reply.mission_id().c_str(),
                reply.duration_s(), reply.length_m(),
                reply.feasibility().feasible() ? "within the wheel bounds" : "outside the wheel bounds in places");
    if (!reply.feasibility().report().empty()) std::printf("%s", reply.feasibility().report().c_str());
    return kExitOk;
  }
  if (*start) {
    v1::StartRequest request;
    request.set_lease_id(lease_id);
    request.set_mission_id(mission_id);
    v1::CommandReply reply;
    context_for(&context, timeout_s);
    const grpc::Status s = stub->Start(&context, request, &reply);
    return s.ok() ? print_command(reply) : fail("Start", address, s);
  }
  if (*pause || *resume || *abort) {
    v1::CommandRequest request;
    request.set_lease_id(lease_id);
    v1::CommandReply reply;
    context_for(&context, timeout_s);
    const char* what = *pause ? "Pause" : *resume ? "Resume" : "Abort";
    const grpc::Status s = *pause    ? stub->Pause(&context, request, &reply)
                           : *resume ? stub->Resume(&context, request, &reply)
                                     : stub->Abort(&context, request, &reply);
    return s.ok() ? print_command(reply) : fail(what, address, s);
  }
  if (*status) {
    v1::Status reply;
    context_for(&context, timeout_s);
    const grpc::Status s = stub->GetStatus(&context, v1::StatusRequest(), &reply);
    if (!s.ok()) return fail("GetStatus", address, s);
    if (json) {
      std::printf("%s\n", status_json(reply).dump().c_str());
    } else {
      std::printf("mode %s%s%s\nmission %s (loaded: %s)\nprogress %.1f / %.1f s, eta %.1f s\n",
                  v1::Mode_Name(reply.mode()).substr(5).c_str(), reply.reason().empty() ? "" : ": ",
                  reply.reason().c_str(), reply.mission_id().empty() ? "(none)" : reply.mission_id().c_str(),
                  reply.loaded_mission_id().empty() ? "none" : reply.loaded_mission_id().c_str(),
                  reply.progress().trajectory_time_s(), reply.progress().duration_s(),
                  reply.progress().eta_s());
      if (!reply.hold_reason().empty()) std::printf("holding: %s\n", reply.hold_reason().c_str());
      std::printf("lease %s\n", reply.lease().held() ? reply.lease().holder().c_str() : "free");
    }
    return kExitOk;
  }
  if (*watch) {
    v1::WatchRequest request;
    request.set_rate_hz(rate_hz);
    if (!token.empty()) context.AddMetadata("authorization", "Bearer " + token);
    auto reader = stub->Watch(&context, request);
    v1::Status reply;
    long n = 0;
    while ((count == 0 || n < count) && reader->Read(&reply)) {
      std::printf("%s\n", status_json(reply).dump().c_str());
      std::fflush(stdout);
      ++n;
    }
    if (count != 0 && n >= count) {
      context.TryCancel();
      return kExitOk;
    }
    const grpc::Status s = reader->Finish();
    return s.ok() ? kExitOk : fail("Watch", address, s);
  }
  // lease
  v1::LeaseReply reply;
  context_for(&context, timeout_s);
  if (*acquire) {
    v1::AcquireLeaseRequest request;
    request.set_client(client);
    request.set_take_over(take_over);
    const grpc::Status s = stub->AcquireLease(&context, request, &reply);
    if (!s.ok()) return fail("AcquireLease", address, s);
    std::printf("%s\n", reply.lease_id().c_str());
    std::fprintf(stderr, "%s: lease held by %s; keep it alive at least every %.3g s\n", kTool,
                 reply.holder().c_str(), reply.timeout_s());
    return kExitOk;
  }
  v1::LeaseRequest request;
  request.set_lease_id(lease_id);
  const grpc::Status s = *keepalive ? stub->KeepAlive(&context, request, &reply)
                                    : stub->ReleaseLease(&context, request, &reply);
  return s.ok() ? kExitOk : fail(*keepalive ? "KeepAlive" : "ReleaseLease", address, s);
}
