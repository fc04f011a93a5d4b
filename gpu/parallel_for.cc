#include "gpu/parallel_for.h"

#include <sched.h>

namespace voxel::gpu {

int CurrentCpu() { return sched_getcpu(); }

void LeaveCpu(int cpu) {
  if (cpu < 0 || sched_getcpu() != cpu) return;
  cpu_set_t allowed;
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0 || !CPU_ISSET(cpu, &allowed) ||
      CPU_COUNT(&allowed) < 2)
    return;
  cpu_set_t elsewhere = allowed;
  CPU_CLR(cpu, &elsewhere);
  // Setting a mask without the current CPU migrates the thread before the call returns.
  if (sched_setaffinity(0, sizeof(elsewhere), &elsewhere) != 0) return;
  sched_setaffinity(0, sizeof(allowed), &allowed);
}

}  // namespace voxel::gpu
