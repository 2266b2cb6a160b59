// SIGTERM / SIGINT / SIGHUP / SIGQUIT for skid-nmpcd and skid-sim: the handler only records the signal, the loops
// poll stop_signal() once per cycle and leave through their STOP path.
#pragma once

namespace skid {

// Installs the handler for SIGTERM, SIGINT, SIGHUP and SIGQUIT (idempotent).
void install_stop_signals();
// The signal that asked the process to stop, 0 until one arrived.
int stop_signal();
// After install_stop_signals: SIGHUP asks for a configuration reload instead (skid-nmpcd,
// docs/daemon.md "Reload"); reload_requests() counts them.
void install_reload_signal();
long reload_requests();

}  // namespace skid
