#include "skid/text_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace skid {

namespace {

const char* kind(mode_t m) {
  if (S_ISDIR(m)) return "directory";
  if (S_ISFIFO(m)) return "FIFO";
  if (S_ISCHR(m)) return "character device";
  if (S_ISBLK(m)) return "block device";
  if (S_ISSOCK(m)) return "socket";
  return "special file";
}

TextFileError fail(TextFileError e, const std::string& path, const std::string& why,
                   std::string* error) {
  if (error) *error = path + ": " + why;
  return e;
}

}  // namespace

TextFileError read_text_file(const std::string& path, std::size_t max_bytes, std::string* text,
                             std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) {
    return fail(TextFileError::kCannotOpen, path, std::string("cannot open: ") + std::strerror(errno),
                error);
  }
  struct stat st;
  TextFileError result = TextFileError::kNone;
  std::string why;
  if (::fstat(fd, &st) != 0) {
    result = TextFileError::kReadError;
    why = std::string("cannot stat: ") + std::strerror(errno);
  } else if (!S_ISREG(st.st_mode)) {
    result = TextFileError::kNotRegular;
    why = std::string("not a regular file (") + kind(st.st_mode) + ")";
  } else if (static_cast<unsigned long long>(st.st_size) > max_bytes) {
    result = TextFileError::kTooLarge;
    why = "too large (" + std::to_string(st.st_size) + " bytes, at most " +
          std::to_string(max_bytes) + ")";
  } else if (text) {
    text->clear();
    text->reserve(static_cast<std::size_t>(st.st_size));
    char buf[65536];
    while (true) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        result = TextFileError::kReadError;
        why = std::string("cannot read: ") + std::strerror(errno);
        break;
      }
      if (n == 0) break;
      text->append(buf, static_cast<std::size_t>(n));
      if (text->size() > max_bytes) {  // grew while being read
        result = TextFileError::kTooLarge;
        why = "too large (more than " + std::to_string(max_bytes) + " bytes)";
        break;
      }
    }
  }
  ::close(fd);
  if (result != TextFileError::kNone) return fail(result, path, why, error);
  return TextFileError::kNone;
}

}  // namespace skid
