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
  if (error) *error = printable_text(path) + ": " + why;
  return e;
}

// Length of the well-formed UTF-8 sequence of a printable character at s[i] (2..4), else 0.
std::size_t utf8_printable_length(const std::string& s, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
    if (c == 0xC2) lo = 0xA0;  // U+0080..U+009F: C1 control characters
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;  // overlong
    if (c == 0xED) hi = 0x9F;  // UTF-16 surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;  // overlong
    if (c == 0xF4) hi = 0x8F;  // beyond U+10FFFF
  } else {
    return 0;
  }
  if (i + n > s.size() || byte(i + 1) < lo || byte(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
  return n;
}

}  // namespace

std::string printable_text(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    if (const std::size_t n = utf8_printable_length(text, i)) {
      out.append(text, i, n);
      i += n;
      continue;
    }
    static const char kHex[] = "0123456789abcdef";
    out += "\\x";
    out += kHex[c >> 4];
    out += kHex[c & 0x0F];
    ++i;
  }
  return out;
}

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
