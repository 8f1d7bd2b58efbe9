/*
 * fuzz.h: the entry point every harness in tests/fuzz defines, as
 * libFuzzer calls it.  Built twice: with clang -fsanitize=fuzzer for
 * 'make fuzz', and with gcc plus driver.c (a main that feeds it each
 * file named on the command line) for the corpus regression in
 * 'make check'.
 */
#ifndef FUZZ_H
#define FUZZ_H

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#endif
