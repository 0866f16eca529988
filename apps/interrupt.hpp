#pragma once
// Ctrl-C for the long commands (track, render, synth; docs/RELIABILITY.md, "Interrupts"):
// SIGINT or SIGTERM sets a flag that their frame loops read, so they stop at the next frame,
// keep what was done and exit with kInterruptedExitCode. The handler is one-shot
// (SA_RESETHAND): a second Ctrl-C while a command winds up ends it at once, as without it.
// A SIGINT ignored on entry (a background job of a non-interactive shell, nohup) stays ignored.
#include <csignal>
#include <signal.h>  // sigaction (POSIX)

namespace anatomirror::apps {

/// Exit code of a command stopped by SIGINT or SIGTERM: 128 + SIGINT, what shells report.
inline constexpr int kInterruptedExitCode = 130;

namespace detail {
inline volatile std::sig_atomic_t interrupt_signal = 0;  // the signal received, 0 if none
inline void on_interrupt(int signal) { interrupt_signal = signal; }
}  // namespace detail

/// Installs the handler for SIGINT and SIGTERM, once per process (later calls do nothing).
inline void install_interrupt_handler() {
  static const bool installed = [] {
    struct sigaction action {};
    action.sa_handler = &detail::on_interrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART | SA_RESETHAND;  // reads and writes go on; one shot
    struct sigaction old {};
    if (sigaction(SIGINT, nullptr, &old) == 0 && old.sa_handler != SIG_IGN) sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
    return true;
  }();
  (void)installed;
}

/// True once SIGINT or SIGTERM has arrived (after install_interrupt_handler).
inline bool interrupted() { return detail::interrupt_signal != 0; }

/// "SIGINT" or "SIGTERM", for messages; "signal" before any.
inline const char* interrupt_name() {
  return detail::interrupt_signal == SIGTERM ? "SIGTERM" : detail::interrupt_signal == SIGINT ? "SIGINT" : "signal";
}

}  // namespace anatomirror::apps
