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
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "skid/operator/v1/operator.grpc.pb.h"
#include "skid_version.hpp"
#include "runtime/tool_cli.hpp"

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

// The command line: the connection's flags, then those of the one command given.
struct Flags {
  std::string address = "127.0.0.1:50051", token_file, tls_ca_file, lease_id;
  double timeout_s = 5.0;
  std::string file, frame = "map", mission_id;  // load, start
  bool daemon_path = false;
  double speed = 0.0;
  bool json = false;  // status
  double rate_hz = 10.0;  // watch
  long count = 0;
  std::string client = "skid-nmpcctl";  // lease acquire
  bool take_over = false;
};

// The subcommands, to tell after parsing which one was given.
struct Commands {
  CLI::App *load, *start, *pause, *resume, *abort, *status, *watch, *acquire, *keepalive, *release;
};

void add_connection_flags(CLI::App& app, Flags* f) {
  app.add_option("--address", f->address, "the daemon's operator.listen (HOST:PORT)")->capture_default_str();
  app.add_option("--token-file", f->token_file, "send this file's token (operator.token_file)");
  app.add_option("--tls-ca", f->tls_ca_file,
                 "connect with TLS, trusting this CA certificate (PEM; operator.tls_cert_file's issuer)");
  app.add_option("--timeout-s", f->timeout_s, "how long a call may take (LoadMission: 10 x this)")
      ->check(skid::bounded(0.1, 3600.0))
      ->capture_default_str();
}

Commands add_commands(CLI::App& app, Flags* f) {
  const auto add_lease = [f](CLI::App* sub) {
    sub->add_option("--lease", f->lease_id,
                    "the held lease (lease acquire); without it the command is a one-shot call, "
                    "allowed only while nobody holds the lease");
  };
  Commands c{};
  c.load = app.add_subcommand("load", "load a mission (it starts with 'start')");
  c.load->add_option("FILE", f->file, "trajectory: a local CSV file sent as points, or with --path a "
                                      "file on the daemon's machine (CSV or TUM)")->required();
  c.load->add_flag("--path", f->daemon_path, "FILE is a path on the daemon's machine, read there");
  c.load->add_option("--speed", f->speed, "a speed limit [m/s] (0: the reference's own)")
      ->check(skid::bounded(0.0, 100.0));
  c.load->add_option("--frame", f->frame, "map, or start_relative (anchored where the platform is at start)")
      ->check(CLI::IsMember({"map", "start_relative"}))
      ->capture_default_str();
  c.load->add_option("--id", f->mission_id, "the mission's id (default: the daemon names it)");
  add_lease(c.load);
  c.start = app.add_subcommand("start", "start the loaded mission (or the start-up mission)");
  c.start->add_option("--id", f->mission_id, "the loaded mission's id (refused if another is loaded)");
  add_lease(c.start);
  c.pause = app.add_subcommand("pause", "controlled stop; the trajectory clock waits");
  add_lease(c.pause);
  c.resume = app.add_subcommand("resume", "rejoin the paused mission");
  add_lease(c.resume);
  c.abort = app.add_subcommand("abort", "stop and clear the mission");
  add_lease(c.abort);
  c.status = app.add_subcommand("status", "print the daemon's status");
  c.status->add_flag("--json", f->json, "one JSON object (every Status field)");
  c.watch = app.add_subcommand("watch", "print the status as JSON lines until interrupted");
  c.watch->add_option("--rate", f->rate_hz, "statuses per second")->check(skid::bounded(1.0, 50.0))
      ->capture_default_str();
  c.watch->add_option("--count", f->count, "stop after this many (0: never)")
      ->check(CLI::Range(0L, 1000000000L));
  CLI::App* lease = app.add_subcommand("lease", "the operator lease: acquire, keepalive, release");
  lease->require_subcommand(1);
  c.acquire = lease->add_subcommand("acquire", "acquire the lease; prints its id");
  c.acquire->add_option("--client", f->client, "a name for logs and results")->capture_default_str();
  c.acquire->add_flag("--take-over", f->take_over, "take it from the client holding it");
  c.keepalive = lease->add_subcommand("keepalive", "extend the lease once");
  c.keepalive->add_option("LEASE_ID", f->lease_id, "the lease")->required();
  c.release = lease->add_subcommand("release", "release the lease");
  c.release->add_option("LEASE_ID", f->lease_id, "the lease")->required();
  return c;
}

// --help's end: the commands in one place, then the exit codes.
std::string help_text_footer() {
  return std::string("Commands (each has --help):\n"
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
             "none (flags only); the daemon's operator section: docs/operator.md");
}

// The stub and what every call sends with it (the deadline, the token).
struct Client {
  std::string address, token;
  std::unique_ptr<v1::Operator::Stub> stub;

  void set_up(grpc::ClientContext* c, double seconds) const {
    c->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(static_cast<long>(seconds * 1000.0)));
    if (!token.empty()) c->AddMetadata("authorization", "Bearer " + token);
  }
};

// The channel to the daemon, with --token-file and --tls-ca read first (each fails with 66 before
// anything is sent). 0 when connected, else the exit code.
int open_channel(const Flags& f, Client* client) {
  std::string error;
  if (!f.token_file.empty()) {
    client->token = read_token(f.token_file, &error);
    if (client->token.empty()) {
      skid::report(kTool, "%s", error.c_str());
      return skid::kExitNoInput;
    }
  }
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!f.tls_ca_file.empty()) {
    std::ifstream in(f.tls_ca_file);
    std::stringstream pem;
    pem << in.rdbuf();
    if (!in || pem.str().empty()) {
      skid::report(kTool, "--tls-ca %s: cannot be read", f.tls_ca_file.c_str());
      return skid::kExitNoInput;
    }
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = pem.str();
    credentials = grpc::SslCredentials(options);
  }
  client->address = f.address;
  client->stub = v1::Operator::NewStub(grpc::CreateChannel(f.address, credentials));
  return kExitOk;
}

int print_command(const v1::CommandReply& r) {
  std::printf("mission %s, mode %s%s%s\n", r.mission_id().empty() ? "(none)" : r.mission_id().c_str(),
              v1::Mode_Name(r.mode()).substr(5).c_str(), r.detail().empty() ? "" : ": ",
              r.detail().c_str());
  return kExitOk;
}

int load_mission(const Client& client, const Flags& f) {
  v1::LoadMissionRequest request;
  request.set_mission_id(f.mission_id);
  request.set_frame(f.frame == "map" ? v1::FRAME_MAP : v1::FRAME_START_RELATIVE);
  request.set_max_speed_mps(f.speed);
  request.set_lease_id(f.lease_id);
  std::string error;
  if (f.daemon_path) {
    request.set_file(f.file);
  } else if (!read_points(f.file, request.mutable_points(), &error)) {
    skid::report(kTool, "%s", error.c_str());
    return std::ifstream(f.file) ? skid::kExitDataErr : skid::kExitNoInput;
  }
  grpc::ClientContext context;
  v1::LoadMissionReply reply;
  client.set_up(&context, 10.0 * f.timeout_s);
  const grpc::Status s = client.stub->LoadMission(&context, request, &reply);
  if (!s.ok()) return fail("LoadMission", client.address, s);
  std::printf("loaded mission %s: %.2f s, %.2f m, %s\n", reply.mission_id().c_str(),
              reply.duration_s(), reply.length_m(),
              reply.feasibility().feasible() ? "within the wheel bounds" : "outside the wheel bounds in places");
  if (!reply.feasibility().report().empty()) std::printf("%s", reply.feasibility().report().c_str());
  return kExitOk;
}

int start_mission(const Client& client, const Flags& f) {
  v1::StartRequest request;
  request.set_lease_id(f.lease_id);
  request.set_mission_id(f.mission_id);
  grpc::ClientContext context;
  v1::CommandReply reply;
  client.set_up(&context, f.timeout_s);
  const grpc::Status s = client.stub->Start(&context, request, &reply);
  return s.ok() ? print_command(reply) : fail("Start", client.address, s);
}

// pause, resume or abort: one request type and one reply for the three.
int command_mission(const Client& client, const Flags& f, const Commands& c) {
  v1::CommandRequest request;
  request.set_lease_id(f.lease_id);
  grpc::ClientContext context;
  v1::CommandReply reply;
  client.set_up(&context, f.timeout_s);
  const char* what = *c.pause ? "Pause" : *c.resume ? "Resume" : "Abort";
  const grpc::Status s = *c.pause    ? client.stub->Pause(&context, request, &reply)
                         : *c.resume ? client.stub->Resume(&context, request, &reply)
                                     : client.stub->Abort(&context, request, &reply);
  return s.ok() ? print_command(reply) : fail(what, client.address, s);
}

int print_status(const Client& client, const Flags& f) {
  grpc::ClientContext context;
  v1::Status reply;
  client.set_up(&context, f.timeout_s);
  const grpc::Status s = client.stub->GetStatus(&context, v1::StatusRequest(), &reply);
  if (!s.ok()) return fail("GetStatus", client.address, s);
  if (f.json) {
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

// The stream has no deadline: it runs until --count statuses or until interrupted.
int watch_status(const Client& client, const Flags& f) {
  grpc::ClientContext context;
  v1::WatchRequest request;
  request.set_rate_hz(f.rate_hz);
  if (!client.token.empty()) context.AddMetadata("authorization", "Bearer " + client.token);
  auto reader = client.stub->Watch(&context, request);
  v1::Status reply;
  long n = 0;
  while ((f.count == 0 || n < f.count) && reader->Read(&reply)) {
    std::printf("%s\n", status_json(reply).dump().c_str());
    std::fflush(stdout);
    ++n;
  }
  if (f.count != 0 && n >= f.count) {
    context.TryCancel();
    return kExitOk;
  }
  const grpc::Status s = reader->Finish();
  return s.ok() ? kExitOk : fail("Watch", client.address, s);
}

// lease acquire prints the id on stdout (for scripts) and the holder and timeout on stderr.
int lease_call(const Client& client, const Flags& f, const Commands& c) {
  grpc::ClientContext context;
  v1::LeaseReply reply;
  client.set_up(&context, f.timeout_s);
  if (*c.acquire) {
    v1::AcquireLeaseRequest request;
    request.set_client(f.client);
    request.set_take_over(f.take_over);
    const grpc::Status s = client.stub->AcquireLease(&context, request, &reply);
    if (!s.ok()) return fail("AcquireLease", client.address, s);
    std::printf("%s\n", reply.lease_id().c_str());
    std::fprintf(stderr, "%s: lease held by %s; keep it alive at least every %.3g s\n", kTool,
                 reply.holder().c_str(), reply.timeout_s());
    return kExitOk;
  }
  v1::LeaseRequest request;
  request.set_lease_id(f.lease_id);
  const grpc::Status s = *c.keepalive ? client.stub->KeepAlive(&context, request, &reply)
                                      : client.stub->ReleaseLease(&context, request, &reply);
  return s.ok() ? kExitOk : fail(*c.keepalive ? "KeepAlive" : "ReleaseLease", client.address, s);
}

// The one call the command line names; its exit code.
int run_command(const Client& client, const Flags& f, const Commands& c) {
  if (*c.load) return load_mission(client, f);
  if (*c.start) return start_mission(client, f);
  if (*c.pause || *c.resume || *c.abort) return command_mission(client, f, c);
  if (*c.status) return print_status(client, f);
  if (*c.watch) return watch_status(client, f);
  return lease_call(client, f, c);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-nmpcctl: command skid-nmpcd over its gRPC operator interface"};
  skid::add_version_flag(app, kTool);
  app.require_subcommand(1);
  Flags flags;
  add_connection_flags(app, &flags);
  const Commands commands = add_commands(app, &flags);
  app.footer(help_text_footer());
  if (const int rc = skid::parse_flags(app, kTool, argc, argv); rc >= 0) return rc;

  Client client;
  if (const int rc = open_channel(flags, &client)) return rc;
  return run_command(client, flags, commands);
}
