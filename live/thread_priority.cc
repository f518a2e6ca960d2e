#include "live/thread_priority.h"

#include <cstring>

#include <pthread.h>
#include <sched.h>

namespace glint::live {

bool SetCurrentThreadRealtime(int priority, std::string* error) {
  sched_param param{};
  param.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc == 0) return true;
  if (error)
    *error =
        std::string("real-time scheduling (SCHED_FIFO ") + std::to_string(priority) + ") refused: " + std::strerror(rc);
  return false;
}

}  // namespace glint::live
