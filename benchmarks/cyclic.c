/* The machine's own 2 kHz ceiling, without Python or ROS (docs/realtime.md).
 *
 *   cc -O2 -o /tmp/cyclic benchmarks/cyclic.c && /tmp/cyclic 0 && /tmp/cyclic 80
 *
 * Argument: SCHED_FIFO priority (0 = default scheduler). Sleeps to absolute 0.5 ms deadlines
 * for 4 s (clock_nanosleep, TIMER_ABSTIME) and counts a period as missed when it wakes more
 * than one period late, as rcl's timers skip such periods. Prints the fraction of periods run.
 */
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

int main(int argc, char **argv) {
  int prio = argc > 1 ? atoi(argv[1]) : 0;
  if (prio) {
    struct sched_param sp = {.sched_priority = prio};
    if (sched_setscheduler(0, SCHED_FIFO, &sp)) perror("sched_setscheduler");
  }
  const long long P = 500000, N = 8000;
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  long long start = t.tv_sec * 1000000000LL + t.tv_nsec, next = start + P, end = start + N * P;
  long long ran = 0, prev = start, max_gap = 0;
  while (next < end) {
    struct timespec d = {next / 1000000000LL, next % 1000000000LL};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &d, NULL);
    clock_gettime(CLOCK_MONOTONIC, &t);
    long long now = t.tv_sec * 1000000000LL + t.tv_nsec, late = (now - next) / P;
    if (now - prev > max_gap) max_gap = now - prev;
    prev = now;
    ran++;
    next += ((late > 0 ? late : 0) + 1) * P;
  }
  printf("priority %d: %.2f %% of %lld periods ran, longest gap %.2f ms\n", prio,
         100.0 * ran / N, N, max_gap / 1e6);
  return 0;
}
