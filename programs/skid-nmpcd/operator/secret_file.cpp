#include "skid-nmpcd/operator/secret_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace skid {

namespace {
constexpr off_t kMaxCredentialBytes = 1 << 20;  // a certificate chain fits; /dev/zero does not

std::string octal_mode(mode_t m) {
  char b[8];
  std::snprintf(b, sizeof b, "%04o", static_cast<unsigned>(m & 07777));
  return b;
}
}  // namespace

bool read_credential_file(const std::string& key_name, const std::string& path,
                          FileSecrecy secrecy, std::string* text, std::string* error) {
  text->clear();
  const auto refuse = [&](const std::string& rule, const std::string& detail) {
    *error = key_name + ": must be " + rule + ", got '" + path + "'" + detail;
    return false;
  };
  // No symbolic links (they could point anywhere) and no blocking on a FIFO at start-up.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return refuse("a readable file", std::string(" (") + std::strerror(errno) + ")");
  struct stat st {};
  std::string rule, detail;
  if (::fstat(fd, &st) != 0) {
    rule = "a readable file";
    detail = std::string(" (") + std::strerror(errno) + ")";
  } else if (!S_ISREG(st.st_mode)) {
    rule = "a regular file";
  } else if (secrecy == FileSecrecy::kSecret && (st.st_mode & 077) != 0) {
    rule = "readable by its owner only (chmod 600)";
    detail = " (mode " + octal_mode(st.st_mode) + ")";
  } else if (secrecy == FileSecrecy::kSecret && st.st_uid != ::geteuid() && st.st_uid != 0) {
    rule = "owned by this process's user or root";
    detail = " (owner uid " + std::to_string(st.st_uid) + ")";
  } else if (st.st_size <= 0 || st.st_size > kMaxCredentialBytes) {
    rule = "a non-empty file of at most " + std::to_string(kMaxCredentialBytes) + " bytes";
    detail = " (" + std::to_string(static_cast<long long>(st.st_size)) + " bytes)";
  }
  if (!rule.empty()) {
    ::close(fd);
    return refuse(rule, detail);
  }
  std::string buffer(static_cast<size_t>(st.st_size), '\0');
  const ssize_t n = ::read(fd, buffer.data(), buffer.size());
  ::close(fd);
  if (n != static_cast<ssize_t>(buffer.size())) return refuse("a readable file", " (short read)");
  *text = std::move(buffer);
  return true;
}

}  // namespace skid
