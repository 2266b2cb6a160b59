#include "runtime/daemon_io.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <fstream>

#include "skid/text_file.hpp"
#include "runtime/udp.hpp"

namespace skid {

namespace {
bool file_exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// The folder named in kBuildTreeConfigFile beside the running executable; empty when there is
// none (an installed binary).
std::string build_tree_config_dir() {
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return "";
  std::string dir(exe, static_cast<std::size_t>(n));
  dir.resize(dir.rfind('/') + 1);
  std::ifstream f(dir + kBuildTreeConfigFile);
  std::string line;
  if (!f || !std::getline(f, line)) return "";
  return line;
}
}  // namespace

std::string default_config_path(const std::string& name) {
  const std::string build_dir = build_tree_config_dir();
  if (!build_dir.empty() && file_exists(build_dir + "/" + name)) return build_dir + "/" + name;
  return std::string(kSystemConfigDir) + "/" + name;
}

bool resolve_addresses(const DaemonParams& d, std::string* error) {
  boost::asio::ip::udp::endpoint ep;
  const struct {
    const char* key;
    const std::string& address;
    int port;
  } addresses[] = {{"daemon.bind_address", d.bind_address, d.pose_port},
                   {"daemon.command_address", d.command_address, d.command_port}};
  for (const auto& a : addresses) {
    std::string e;
    if (!UdpEndpoint::make_endpoint(a.address, static_cast<uint16_t>(a.port), &ep, &e)) {
      *error = std::string(a.key) + ": " + e;
      return false;
    }
  }
  for (std::size_t i = 0; i < d.allowed_senders.size(); ++i) {
    AllowedSender a;  // as UdpEndpoint::open reads it
    if (!parse_allowed_sender(d.allowed_senders[i], &a)) {
      *error = "daemon.allowed_senders[" + std::to_string(i) + "]: '" + d.allowed_senders[i] +
               "' is not " + kAllowedSenderRule;
      return false;
    }
  }
  return true;
}

bool check_binds(const DaemonParams& d, std::string* error) {
  boost::asio::io_context io;
  UdpEndpoint pose(io), wheel(io);
  std::string e;
  if (!pose.open(d.bind_address, static_cast<uint16_t>(d.pose_port), d.allowed_senders, &e)) {
    *error = "daemon.pose_port: " + e;
    return false;
  }
  if (!wheel.open(d.bind_address, static_cast<uint16_t>(d.wheel_port), d.allowed_senders, &e)) {
    *error = "daemon.wheel_port: " + e;
    return false;
  }
  return true;
}

}  // namespace skid
