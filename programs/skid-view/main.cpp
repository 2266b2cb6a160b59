// skid-view: the live view of skid-nmpcd (docs/view.md). A client of the daemon's Watch stream
// (gRPC) that serves a web page (HTTP + WebSocket, Boost.Beast) and the Foxglove WebSocket
// protocol. A separate process: the daemon never waits on a viewer, and a viewer that fails
// takes nothing with it.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>

#include "skid-view/foxglove_protocol.hpp"
#include "skid-view/http_server.hpp"
#include "skid_version.hpp"
#include "skid-view/status_json.hpp"
#include "runtime/tool_cli.hpp"
#include "skid-view/view_hub.hpp"
#include "skid-view/watch_client.hpp"

namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
constexpr const char* kTool = "skid-view";

// HOST:PORT (HOST a name or an address, [v6] in brackets) resolved to one endpoint; false and
// *error otherwise.
bool resolve(asio::io_context& io, const char* flag, const std::string& text, tcp::endpoint* out,
             std::string* error) {
  const std::size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) {
    *error = std::string(flag) + " '" + text + "' is not HOST:PORT";
    return false;
  }
  std::string host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (port.find_first_not_of("0123456789") != std::string::npos || port.size() > 5 || std::stoi(port) > 65535) {
    *error = std::string(flag) + " '" + text + "': the port must be a number in [0, 65535]";
    return false;
  }
  boost::system::error_code ec;
  tcp::resolver resolver(io);
  const auto results = resolver.resolve(host, port, tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty()) {
    *error = std::string(flag) + " '" + text + "': " + (ec ? ec.message() : std::string("no address"));
    return false;
  }
  *out = results.begin()->endpoint();
  return true;
}

// A file's bytes; empty when it cannot be read.
std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  if (in) text << in.rdbuf();
  return in ? text.str() : std::string();
}

std::string first_line(const std::string& text) {
  std::string line = text.substr(0, text.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  return line;
}

std::string endpoint_text(const tcp::endpoint& e) {
  const std::string a = e.address().to_string();
  return (e.address().is_v6() ? "[" + a + "]" : a) + ":" + std::to_string(e.port());
}

// The command line: the daemon to watch, the two servers, the stream's rate and stall time.
struct Flags {
  std::string daemon = "127.0.0.1:50051", listen = "127.0.0.1:8080", foxglove = "127.0.0.1:8765", token_file,
              tls_ca_file;
  double rate_hz = 20.0, stall_s = 2.0;
  skid::view::Footprint footprint;
};

void add_flags(CLI::App& app, Flags* f) {
  app.add_option("--daemon", f->daemon, "the daemon's operator.listen (HOST:PORT)")->capture_default_str();
  app.add_option("--listen", f->listen, "the page's HTTP server (HOST:PORT; port 0: any free port)")
      ->capture_default_str();
  app.add_option("--foxglove", f->foxglove, "the Foxglove WebSocket server (HOST:PORT; port 0: any free port)")
      ->capture_default_str();
  app.add_option("--rate-hz", f->rate_hz, "the Watch rate: statuses per second to every client")
      ->check(skid::bounded(1.0, 50.0))->capture_default_str();
  app.add_option("--stall-s", f->stall_s, "no status for this long: the stream counts as lost and is reopened")
      ->check(skid::bounded(0.5, 60.0))->capture_default_str();
  app.add_option("--token-file", f->token_file, "send this file's token (the daemon's operator.token_file)");
  app.add_option("--tls-ca", f->tls_ca_file,
                 "connect with TLS, trusting this CA certificate (PEM; operator.tls_cert_file's issuer)");
  app.add_option("--footprint-length-m", f->footprint.length_m, "the platform's length drawn at the estimate")
      ->check(skid::bounded(0.1, 50.0))->capture_default_str();
  app.add_option("--footprint-width-m", f->footprint.width_m, "the platform's width drawn at the estimate")
      ->check(skid::bounded(0.1, 50.0))->capture_default_str();
  app.footer(skid::help_footer(
      {{0, "stopped by SIGTERM or SIGINT"},
       {skid::kExitUsage, "bad flags or arguments (an address that is not HOST:PORT or does not resolve)"},
       {skid::kExitNoInput, "--token-file or --tls-ca cannot be read"},
       {skid::kExitOsErr, "a listening port cannot be bound"}},
      "none (flags only); docs/view.md. The daemon being down is not an error: the view says so "
      "and reconnects"));
}

// The Watch stream's options: the daemon, the rate, --token-file (its first line, trailing
// blanks cut) and --tls-ca (the whole PEM); 0, or 66 when a file is unreadable or empty.
int watch_options_of(const Flags& f, skid::view::WatchOptions* options) {
  options->address = f.daemon;
  options->rate_hz = f.rate_hz;
  if (!f.token_file.empty()) {
    std::string token = first_line(read_all(f.token_file));
    if (token.empty()) {
      skid::report(kTool, "--token-file %s: cannot be read or empty", f.token_file.c_str());
      return skid::kExitNoInput;
    }
    options->token = std::move(token);
  }
  if (!f.tls_ca_file.empty()) {
    options->tls_root_pem = read_all(f.tls_ca_file);
    if (options->tls_root_pem.empty()) {
      skid::report(kTool, "--tls-ca %s: cannot be read or empty", f.tls_ca_file.c_str());
      return skid::kExitNoInput;
    }
  }
  return 0;
}

struct Endpoints {
  tcp::endpoint page, foxglove;
};

// The three addresses checked; the two listening ones resolved. The daemon's address is resolved
// by gRPC at each connect (a name may change address); here only its form. 0, or 64.
int resolve_addresses(asio::io_context& io, const Flags& f, Endpoints* endpoints) {
  const std::size_t colon = f.daemon.rfind(':');
  const std::string daemon_port = colon == std::string::npos ? "" : f.daemon.substr(colon + 1);
  if (colon == std::string::npos || colon == 0 || daemon_port.empty() || daemon_port.size() > 5 ||
      daemon_port.find_first_not_of("0123456789") != std::string::npos || std::stoi(daemon_port) < 1 ||
      std::stoi(daemon_port) > 65535) {
    skid::report(kTool, "--daemon '%s' is not HOST:PORT with a port in [1, 65535]", f.daemon.c_str());
    return skid::kExitUsage;
  }
  std::string error;
  if (!resolve(io, "--listen", f.listen, &endpoints->page, &error) ||
      !resolve(io, "--foxglove", f.foxglove, &endpoints->foxglove, &error)) {
    skid::report(kTool, "%s", error.c_str());
    return skid::kExitUsage;
  }
  return 0;
}

struct Listeners {
  std::shared_ptr<skid::view::HttpListener> page, fox;
};

// The page's and the Foxglove server bound, then both started; 0, or 71 naming the one that
// cannot be bound.
int bind_servers(asio::io_context& io, const Flags& f, const Endpoints& endpoints, skid::view::ViewHub& hub,
                 Listeners* listeners) {
  try {
    listeners->page =
        std::make_shared<skid::view::HttpListener>(io, endpoints.page, skid::view::ServerKind::kPage, hub);
  } catch (const boost::system::system_error& e) {
    skid::report(kTool, "--listen %s: %s", f.listen.c_str(), e.code().message().c_str());
    return skid::kExitOsErr;
  }
  try {
    listeners->fox = std::make_shared<skid::view::HttpListener>(io, endpoints.foxglove,
                                                                skid::view::ServerKind::kFoxglove, hub);
  } catch (const boost::system::system_error& e) {
    skid::report(kTool, "--foxglove %s: %s", f.foxglove.c_str(), e.code().message().c_str());
    return skid::kExitOsErr;
  }
  listeners->page->start();
  listeners->fox->start();
  return 0;
}

// The Watch thread builds each status's JSON and Foxglove payloads itself, so that the io
// thread only copies pointers into the clients' queues. *link is the Watch thread's alone.
skid::view::WatchEvents watch_events(asio::io_context& io, skid::view::ViewHub& hub,
                                     const skid::view::Footprint& footprint, skid::view::LinkState* link) {
  skid::view::WatchEvents events;
  events.on_link = [&io, &hub, link](const skid::view::LinkState& l) {
    *link = l;
    asio::post(io, [&hub, l] { hub.on_link(l); });
  };
  events.on_status = [&io, &hub, &footprint, link](const skid::operator_::v1::Status& s) {
    auto prepared = std::make_shared<skid::view::PreparedStatus>();
    prepared->timestamp_ns = static_cast<std::uint64_t>(skid::view::unix_ms_now()) * 1000000ull;
    prepared->page_message = skid::view::page_status_message(s, *link);
    prepared->foxglove = skid::view::foxglove_payloads(s, *link, footprint, prepared->timestamp_ns);
    prepared->mission_id = s.mission_id();
    prepared->reference_xy_m = {s.reference().x_m(), s.reference().y_m()};
    prepared->estimate_xy_m = {s.estimate().x_m(), s.estimate().y_m()};
    prepared->has_pose = s.estimator().has_pose();
    asio::post(io, [&hub, prepared] { hub.on_status(*prepared); });
  };
  return events;
}

// Four times a second: the link to the clients while the daemon is down, and the stall watch
// (a stream that is open but silent: the daemon's host or loop hangs).
void tick(asio::steady_timer& ticker, skid::view::ViewHub& hub, skid::view::WatchClient& watch,
          double stall_s) {
  ticker.expires_after(std::chrono::milliseconds(250));
  ticker.async_wait([&ticker, &hub, &watch, stall_s](boost::system::error_code ec) {
    if (ec) return;
    hub.tick();
    if (hub.link().connected && skid::view::unix_ms_now() - hub.last_status_unix_ms() > stall_s * 1000.0)
      watch.restart_stream("no status for " + std::to_string(stall_s).substr(0, 4) + " s");
    tick(ticker, hub, watch, stall_s);
  });
}

// SIGINT or SIGTERM: both servers and the ticker stop, and with them io.run().
void stop_on_signal(asio::signal_set& signals, const Listeners& listeners, asio::steady_timer& ticker,
                    asio::io_context& io) {
  signals.async_wait([&listeners, &ticker, &io](boost::system::error_code, int) {
    listeners.page->stop();
    listeners.fox->stop();
    ticker.cancel();
    io.stop();
  });
}

// One line on stdout with the bound ports (port 0 picks one), for scripts and tests.
void print_ports(const Listeners& listeners, const std::string& daemon) {
  std::printf("skid-view page http://%s/ foxglove ws://%s daemon %s\n",
              endpoint_text(listeners.page->local_endpoint()).c_str(),
              endpoint_text(listeners.fox->local_endpoint()).c_str(), daemon.c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-view: the live view of skid-nmpcd: a web page and a Foxglove WebSocket server, "
               "fed by the daemon's Watch stream"};
  skid::add_version_flag(app, kTool);
  Flags flags;
  add_flags(app, &flags);
  if (const int rc = skid::parse_flags(app, kTool, argc, argv); rc >= 0) return rc;

  skid::view::WatchOptions watch_options;
  if (const int rc = watch_options_of(flags, &watch_options)) return rc;
  asio::io_context io(1);
  Endpoints endpoints;
  if (const int rc = resolve_addresses(io, flags, &endpoints)) return rc;
  skid::view::ViewHub hub(flags.footprint, flags.daemon, skid::view::HubLimits{});
  Listeners listeners;
  if (const int rc = bind_servers(io, flags, endpoints, hub, &listeners)) return rc;

  skid::view::LinkState link;
  link.daemon = flags.daemon;
  skid::view::WatchClient watch(watch_options, watch_events(io, hub, flags.footprint, &link));
  asio::steady_timer ticker(io);
  tick(ticker, hub, watch, flags.stall_s);
  asio::signal_set signals(io, SIGINT, SIGTERM);
  stop_on_signal(signals, listeners, ticker, io);

  print_ports(listeners, flags.daemon);
  watch.start();
  io.run();
  watch.stop();
  return 0;
}
