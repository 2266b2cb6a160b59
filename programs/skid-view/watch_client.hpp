// The daemon's Watch stream on a thread of its own (docs/view.md, "When the daemon is down"):
// reconnects with exponential backoff whenever the stream fails or ends, and says when the link
// goes up or down. The only gRPC code of skid-view; the servers never wait on it.
#pragma once
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "skid-view/link_state.hpp"
#include "skid/operator/v1/operator.pb.h"

namespace grpc {
class ClientContext;
}

namespace skid::view {

struct WatchOptions {
  std::string address = "127.0.0.1:50051";
  double rate_hz = 20.0;
  std::string token;  // non-empty: metadata "authorization: Bearer <token>" (operator.token_file)
  std::string tls_root_pem;  // non-empty: TLS, trusting this CA (operator.tls_cert_file's issuer)
  double backoff_initial_s = 0.25;
  double backoff_max_s = 2.0;
};

struct WatchEvents {
  // Each status, on the Watch thread.
  std::function<void(const ::skid::operator_::v1::Status&)> on_status;
  // Each change of the link (and the first failure before any status), on the Watch thread.
  std::function<void(const LinkState&)> on_link;
};

class WatchClient {
 public:
  WatchClient(WatchOptions options, WatchEvents events);
  ~WatchClient();
  WatchClient(const WatchClient&) = delete;
  WatchClient& operator=(const WatchClient&) = delete;

  void start();
  // Cancels the stream and joins the thread; idempotent.
  void stop();
  // Ends the present call (a stream that has gone quiet: the daemon's loop or host hangs); the
  // thread reconnects after its backoff. Any thread.
  void restart_stream(const std::string& why);

 private:
  void run();
  void set_link(bool connected, const std::string& error);

  WatchOptions options_;
  WatchEvents events_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool running_ = false;
  std::shared_ptr<grpc::ClientContext> call_;
  std::string cancel_reason_;
  // Only on the Watch thread.
  int link_known_ = 0;  // 0: nothing said yet, 1: connected, -1: down
};

std::int64_t unix_ms_now();

}  // namespace skid::view
