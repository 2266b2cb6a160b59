// The operator lease (docs/operator.md, "Lease and heartbeat"): at most one client commands at a
// time. A lease not kept alive for timeout_s lapses. Not thread-safe: OperatorServer holds its
// state mutex around every call.
#pragma once
#include <chrono>
#include <string>

namespace skid {

class LeaseTable {
 public:
  using Clock = std::chrono::steady_clock;
  explicit LeaseTable(double timeout_s) : timeout_s_(timeout_s) {}

  double timeout_s() const { return timeout_s_; }
  // An unexpired lease exists.
  bool held(Clock::time_point now) const;
  // `id` is the unexpired lease.
  bool current(const std::string& id, Clock::time_point now) const;
  // The holder's client name ("" when none is held).
  std::string holder(Clock::time_point now) const { return held(now) ? client_ : std::string(); }
  double expires_in_s(Clock::time_point now) const;

  // A new lease for `client` (a random id): false when another client holds an unexpired one
  // and take_over is false.
  bool acquire(const std::string& client, bool take_over, Clock::time_point now, std::string* id);
  // False when `id` is not the unexpired lease (lapsed, released, taken over or never given).
  bool keep_alive(const std::string& id, Clock::time_point now);
  bool release(const std::string& id, Clock::time_point now);

 private:
  double timeout_s_;
  std::string id_, client_;  // id_ empty: none given
  Clock::time_point renewed_{};
};

// 128 random bits as 32 hex digits (libsodium's randombytes).
std::string random_lease_id();

}  // namespace skid
