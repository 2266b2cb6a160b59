#include "skid-nmpcd/operator/lease.hpp"

#include <sodium.h>

#include <array>
#include <stdexcept>

namespace skid {

bool LeaseTable::held(Clock::time_point now) const {
  return !id_.empty() && std::chrono::duration<double>(now - renewed_).count() < timeout_s_;
}

bool LeaseTable::current(const std::string& id, Clock::time_point now) const {
  return !id.empty() && id == id_ && held(now);
}

double LeaseTable::expires_in_s(Clock::time_point now) const {
  if (!held(now)) return 0.0;
  return timeout_s_ - std::chrono::duration<double>(now - renewed_).count();
}

bool LeaseTable::acquire(const std::string& client, bool take_over, Clock::time_point now,
                         std::string* id) {
  if (held(now) && !take_over) return false;
  id_ = random_lease_id();
  client_ = client;
  renewed_ = now;
  *id = id_;
  return true;
}

bool LeaseTable::keep_alive(const std::string& id, Clock::time_point now) {
  if (!current(id, now)) return false;
  renewed_ = now;
  return true;
}

bool LeaseTable::release(const std::string& id, Clock::time_point now) {
  if (!current(id, now)) return false;
  id_.clear();
  client_.clear();
  return true;
}

std::string random_lease_id() {
  // sodium_init is idempotent and thread-safe; without it randombytes may not be seeded.
  if (sodium_init() < 0) throw std::runtime_error("libsodium failed to initialise");
  std::array<unsigned char, 16> bytes{};
  randombytes_buf(bytes.data(), bytes.size());
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  for (unsigned char b : bytes) {
    hex += kDigits[b >> 4];
    hex += kDigits[b & 15];
  }
  return hex;
}

}  // namespace skid
