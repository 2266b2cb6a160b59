#include "app_config/auth_key.hpp"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace skid {

namespace {
std::string mode_text(mode_t m) {
  char b[16];
  std::snprintf(b, sizeof b, "%04o", static_cast<unsigned>(m & 07777));
  return b;
}
}  // namespace

bool load_auth_key(const std::string& key_name, const std::string& path, protocol::AuthKey* key,
                   std::string* error) {
  *key = protocol::AuthKey();
  if (path.empty()) return true;
  const std::string got = "'" + path + "'";
  auto fail = [&](const std::string& rule, const std::string& detail) {
    *error = key_name + ": must be " + rule + ", got " + got + detail;
    return false;
  };
  if (sodium_init() < 0) return fail("usable (libsodium failed to initialise)", "");
  // O_NOFOLLOW: a symbolic link could point anywhere; O_NONBLOCK: a FIFO must not block start-up.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail("a readable key file", std::string(" (") + std::strerror(errno) + ")");
  struct stat st {};
  bool ok = ::fstat(fd, &st) == 0;
  if (!ok) {
    ::close(fd);
    return fail("a readable key file", std::string(" (") + std::strerror(errno) + ")");
  }
  std::string rule, detail;
  if (!S_ISREG(st.st_mode)) {
    rule = "a regular file";
  } else if ((st.st_mode & 077) != 0) {
    rule = "readable by its owner only (chmod 600)";
    detail = " (mode " + mode_text(st.st_mode) + ")";
  } else if (st.st_uid != ::geteuid() && st.st_uid != 0) {
    rule = "owned by this process's user or root";
    detail = " (owner uid " + std::to_string(st.st_uid) + ")";
  } else if (st.st_size < static_cast<off_t>(protocol::AuthKey::kMinBytes) ||
             st.st_size > static_cast<off_t>(protocol::AuthKey::kMaxBytes)) {
    rule = "a key of " + std::to_string(protocol::AuthKey::kMinBytes) + " to " +
           std::to_string(protocol::AuthKey::kMaxBytes) + " bytes";
    detail = " (" + std::to_string(static_cast<long long>(st.st_size)) + " bytes)";
  }
  if (!rule.empty()) {
    ::close(fd);
    return fail(rule, detail);
  }
  protocol::AuthKey k;
  const ssize_t n = ::read(fd, k.bytes.data(), k.bytes.size());
  ::close(fd);
  if (n != static_cast<ssize_t>(st.st_size)) {
    sodium_memzero(k.bytes.data(), k.bytes.size());
    return fail("a readable key file", " (short read)");
  }
  k.size = static_cast<std::size_t>(n);
  *key = k;
  sodium_memzero(k.bytes.data(), k.bytes.size());
  return true;
}

}  // namespace skid
