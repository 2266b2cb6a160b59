// Reading a whole text file (a config or trajectory file) safely: only a regular file, at most
// max_bytes, opened without blocking. A FIFO, /dev/zero or a terminal named by mistake is
// rejected before a byte is read, so a typo cannot hang the start or exhaust memory.
#pragma once
#include <cstddef>
#include <string>

namespace skid {

enum class TextFileError {
  kNone,
  kCannotOpen,  // missing or no permission (the reason from errno in the message)
  kNotRegular,  // a directory, FIFO, device, socket
  kTooLarge,    // more than max_bytes
  kReadError,   // an I/O error while reading
};

// Opens `path` (O_NONBLOCK: a FIFO without writer does not block) and checks that it is a regular
// file of at most max_bytes; with `text`, also reads it. On failure *error is
// "<path>: <reason>" (e.g. "/dev/zero: not a regular file (character device)").
TextFileError read_text_file(const std::string& path, std::size_t max_bytes, std::string* text,
                             std::string* error);

// `text` safe to echo in a message: bytes that are not printable (control characters, DEL,
// invalid or overlong UTF-8, C1 controls) become \xNN; printable ASCII and well-formed UTF-8 of
// printable characters stay. Idempotent (the escape is printable), so layers may apply it twice.
std::string printable_text(const std::string& text);

constexpr std::size_t kMaxConfigFileBytes = 1u << 20;       // config files are a few KiB
constexpr std::size_t kMaxTrajectoryFileBytes = 64u << 20;  // ~1e6 rows of a few columns

}  // namespace skid
