// SPDX-License-Identifier: MIT
/// @file
/// Process- and thread-level set-up of the Open Dynamics Engine (0.16):
/// dInitODE2 once per process, dAllocateODEDataForThread once per thread
/// (see <ode/odeinit.h>). Every ODE user in examples/ode calls
/// ensure_ode_thread() before touching ODE on a thread; it is cheap after the
/// first call (a thread_local flag).
#pragma once

#include <ode/ode.h>

#include <cstdarg>
#include <mutex>

#include "afford/core/error.hpp"

namespace afford::ode {

namespace detail {
/// ODE prints messages (not errors) through this handler; we silence them:
/// the library never prints, outcomes are data.
inline void silent_message_handler(int /*errnum*/, const char* /*msg*/, va_list /*ap*/) {}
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
    if (dAllocateODEDataForThread(dAllocateMaskAll) == 0) {
      throw invalid_argument("ODE: dAllocateODEDataForThread failed");
    }
    allocated = true;
  }
}

}  // namespace afford::ode
