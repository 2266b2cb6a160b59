#include "runtime/signals.hpp"

#include <atomic>
#include <csignal>
#include <cstring>
#include <initializer_list>

namespace skid {

namespace {
std::atomic<int> g_signal{0};
std::atomic<long> g_reloads{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free store");
static_assert(std::atomic<long>::is_always_lock_free, "the signal handler needs a lock-free add");
extern "C" void on_stop_signal(int sig) { g_signal.store(sig, std::memory_order_relaxed); }
extern "C" void on_reload_signal(int) { g_reloads.fetch_add(1, std::memory_order_relaxed); }
void handle(int sig, void (*handler)(int)) {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  sigaction(sig, &sa, nullptr);
}
}  // namespace

void install_reload_signal() { handle(SIGHUP, on_reload_signal); }

long reload_requests() { return g_reloads.load(std::memory_order_relaxed); }

void install_stop_signals() {
  // SIGHUP (terminal or session gone) and SIGQUIT would otherwise end the process without STOP
  // (SIGQUIT with a core dump): both mean "stop", unless install_reload_signal() follows
  // (skid-nmpcd: systemctl reload).
  for (int sig : {SIGTERM, SIGINT, SIGHUP, SIGQUIT}) handle(sig, on_stop_signal);
}

int stop_signal() { return g_signal.load(std::memory_order_relaxed); }

}  // namespace skid
