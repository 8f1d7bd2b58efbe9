/*
 * clock.h: the clocks the programs time and wait with, in one place.
 *
 *   clk_mono_ms      monotonic milliseconds: phase times, timeouts,
 *                    deadlines within one process
 *   clk_cpu_ms       this thread's CPU milliseconds: what a render cost
 *                    when other work shares the core (the k-d balance)
 *   clk_real_s       wall-clock seconds since the epoch: a time stamp
 *                    one process sends and another on the same host
 *                    compares (the frame message's send time)
 *   clk_deadline     the wall-clock time ms from now, the form
 *                    pthread_cond_timedwait takes
 *
 * Who calls it: common/pe.c, common/comm_loop.c, master/, slave/bell.c.
 * The renderer library (volpack/) keeps its own stage clock: it depends
 * on nothing here.
 */
#ifndef PVR_CLOCK_H
#define PVR_CLOCK_H

#include <time.h>

double clk_mono_ms(void);
double clk_cpu_ms(void);
double clk_real_s(void);
void clk_deadline(struct timespec *ts, long ms);

#endif
