// SPDX-License-Identifier: MIT
/// @file
/// Process- and thread-level set-up of the Open Dynamics Engine (0.16):
/// dInitODE2 once per process, dAllocateODEDataForThread once per thread
/// (see <ode/odeinit.h>). Every ODE user in examples/ode calls
/// ensure_ode_thread() before touching ODE on a thread; it is cheap after the
/// first call (a thread_local flag).
#pragma once

#include <ode/ode.h>

#include <atomic>
#include <cstdarg>
#include <cstdint>
#include <mutex>

#include "afford/core/error.hpp"

namespace afford::ode {

/// Process-wide tallies of ODE's silent LCP failures: dWorldStep's Dantzig
/// solver sometimes gives up on a step ("LCP internal error, s <= 0",
/// reported through dMessage with d_ERR_LCP) and zeroes the remaining
/// constraint forces of that step. `steps` counts such messages (failed
/// solves), `grasps` the simulated grasps with at least one (incremented by
/// OdeGraspSimulator::evaluate). Sums over threads: the same total for any
/// thread count, since each grasp's count depends on the grasp only.
struct LcpFailureTally {
  std::atomic<std::uint64_t> steps{0};
  std::atomic<std::uint64_t> grasps{0};
};

/// The process's LcpFailureTally.
inline LcpFailureTally& lcp_failure_tally() {
  static LcpFailureTally t;
  return t;
}

namespace detail {
/// Failed LCP solves on this thread since it started (read before and after
/// a grasp for the grasp's own count: stepping never leaves the thread).
inline std::uint64_t& thread_lcp_failures() {
  thread_local std::uint64_t n = 0;
  return n;
}

/// ODE prints messages (not errors) through this handler; we silence them
/// (the library never prints, outcomes are data) but count the LCP
/// failures (d_ERR_LCP) per thread and process-wide.
inline void silent_message_handler(int errnum, const char* /*msg*/, va_list /*ap*/) {
  if (errnum != d_ERR_LCP) return;
  ++thread_lcp_failures();
  lcp_failure_tally().steps.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace detail

/// The process-wide lock around ODE collision detection.
///
/// Debian's ODE 0.16 is built without the "OU" option (dGetConfiguration()
/// lists no ODE_OU): its trimesh collider then keeps its working caches in
/// process-wide variables, so dCollide on trimeshes from two threads at once
/// races (observed as results that change with the thread count). Every
/// trimesh collision call and every creation or destruction of trimesh
/// data or geoms in examples/ode holds this mutex. Stepping
/// (dWorldStep) runs unlocked: each world has its own threading context.
inline std::mutex& collision_mutex() {
  static std::mutex m;
  return m;
}

/// Initialises ODE for the process (once, thread-safe) and allocates ODE's
/// per-thread data for the calling thread (once per thread), including the
/// collision data the trimesh collider needs. ODE is never closed: its data
/// lives until the process ends (automatic per-thread clean-up is on, so a
/// thread's data is released when the thread exits).
/// @throws afford::invalid_argument (should not happen) if ODE refuses.
inline void ensure_ode_thread() {
  static std::once_flag once;
  static bool ok = false;
  std::call_once(once, [] {
    ok = dInitODE2(0) != 0;
    if (ok) dSetMessageHandler(&detail::silent_message_handler);
  });
  if (!ok) throw invalid_argument("ODE: dInitODE2 failed");
  thread_local bool allocated = false;
  if (!allocated) {
    if (dAllocateODEDataForThread(static_cast<unsigned>(dAllocateMaskAll)) == 0) {
      throw invalid_argument("ODE: dAllocateODEDataForThread failed");
    }
    allocated = true;
  }
}

}  // namespace afford::ode
