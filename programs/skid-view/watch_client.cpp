#include "skid-view/watch_client.hpp"

#include <grpcpp/grpcpp.h>

#include <algorithm>

#include "skid/operator/v1/operator.grpc.pb.h"

namespace skid::view {

namespace v1 = ::skid::operator_::v1;

std::int64_t unix_ms_now() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

WatchClient::WatchClient(WatchOptions options, WatchEvents events)
    : options_(std::move(options)), events_(std::move(events)) {}

WatchClient::~WatchClient() { stop(); }

void WatchClient::start() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (running_) return;
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void WatchClient::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    running_ = false;
    if (call_) call_->TryCancel();
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void WatchClient::restart_stream(const std::string& why) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (call_) {
    cancel_reason_ = why;
    call_->TryCancel();
  }
}

void WatchClient::set_link(bool connected, const std::string& error) {
  const int state = connected ? 1 : -1;
  if (state == link_known_) return;
  link_known_ = state;
  LinkState link;
  link.connected = connected;
  link.since_unix_ms = unix_ms_now();
  link.daemon = options_.address;
  link.error = error;
  if (events_.on_link) events_.on_link(link);
}

void WatchClient::run() {
  // gRPC's own reconnect backoff (up to 120 s by default) would keep the channel failing fast
  // long after the daemon is back: cap it at ours.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, static_cast<int>(options_.backoff_initial_s * 1000));
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, static_cast<int>(options_.backoff_initial_s * 1000));
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, static_cast<int>(options_.backoff_max_s * 1000));
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  if (!options_.tls_root_pem.empty()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = options_.tls_root_pem;
    credentials = grpc::SslCredentials(ssl);
  }
  const auto channel = grpc::CreateCustomChannel(options_.address, credentials, args);
  const auto stub = v1::Operator::NewStub(channel);
  double backoff_s = options_.backoff_initial_s;
  v1::WatchRequest request;
  request.set_rate_hz(options_.rate_hz);
  for (;;) {
    auto context = std::make_shared<grpc::ClientContext>();
    if (!options_.token.empty()) context->AddMetadata("authorization", "Bearer " + options_.token);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!running_) break;
      call_ = context;
      cancel_reason_.clear();
    }
    auto reader = stub->Watch(context.get(), request);
    v1::Status status;
    bool received = false;
    while (reader->Read(&status)) {
      if (!received) {
        received = true;
        backoff_s = options_.backoff_initial_s;
        set_link(true, "");
      }
      if (events_.on_status) events_.on_status(status);
    }
    const grpc::Status end = reader->Finish();
    std::string why;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      call_.reset();
      if (!running_) break;
      why = cancel_reason_;
    }
    if (why.empty()) why = end.ok() ? "the daemon ended the Watch stream" : end.error_message();
    if (why.empty()) why = "Watch failed (gRPC code " + std::to_string(static_cast<int>(end.error_code())) + ")";
    set_link(false, why);
    std::unique_lock<std::mutex> lock(mutex_);
    wake_.wait_for(lock, std::chrono::duration<double>(backoff_s), [this] { return !running_; });
    if (!running_) break;
    backoff_s = std::min(backoff_s * 2.0, options_.backoff_max_s);
  }
}

}  // namespace skid::view
