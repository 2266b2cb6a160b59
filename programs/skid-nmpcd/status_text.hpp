// The texts of the daemon's periodic status record (docs/daemon.md, "Health"): STATUS= for
// systemd and the status line of the log. Formatted on the status side from the plain numbers
// the real-time loop pushed (control_loop.hpp, Event); never on the loop.
#pragma once
#include <string>

#include "skid-nmpcd/control_loop.hpp"

namespace skid {

// The start gate's refusal against its limit: "start_heading_error 1.57 rad > 0.35".
std::string gate_text(const GateHold& gate);
// The mode: the state's name, or while the start gate holds the wire mode with the refusal and
// how long it has held: "HOLD (start_heading_error 1.57 rad > 0.35, held 3.2 s)".
std::string mode_text(State state, const GateHold& gate);
// The estimator over the run: "fixes <used> gated <n> (<n> in a row, <s> s) odometry <s> s slip
// <radius scale> <ICR expansion> <lateral gain> fix noise <m> m <rad> rad".
std::string estimator_text(const EstimatorReport& e);
// A kStatus record as STATUS= carries it (without "STATUS="): "[FAULT (send) ]<mode> t=<s> s
// error <m> m overruns <n> rejected <n> (bad_auth <n>) send errors <n> <estimator_text>".
std::string status_text(const Event& e);

}  // namespace skid
