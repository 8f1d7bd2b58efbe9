/*
 * clock.c: the programs' clocks (clock.h).
 */
#include "clock.h"

static double ms_of(clockid_t id)
{
    struct timespec t;
    clock_gettime(id, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

double clk_mono_ms(void)
{
    return ms_of(CLOCK_MONOTONIC);
}

double clk_cpu_ms(void)
{
    return ms_of(CLOCK_THREAD_CPUTIME_ID);
}

double clk_real_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (double)t.tv_sec + t.tv_nsec / 1e9;
}

void clk_deadline(struct timespec *ts, long ms)
{
    clock_gettime(CLOCK_REALTIME, ts);
    ts->tv_sec += ms / 1000;
    ts->tv_nsec += ms % 1000 * 1000000L;
    if (ts->tv_nsec >= 1000000000L) {
        ts->tv_sec++;
        ts->tv_nsec -= 1000000000L;
    }
}
