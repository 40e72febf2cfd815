// SPDX-License-Identifier: MIT
// Version numbers and the library-wide macros (GRIDSHIELD_ASSERT, GRIDSHIELD_VERSION).
#pragma once

#include <cstdio>
#include <cstdlib>

#define GRIDSHIELD_VERSION_MAJOR 0
#define GRIDSHIELD_VERSION_MINOR 1
#define GRIDSHIELD_VERSION_PATCH 0
#define GRIDSHIELD_VERSION_STRING "0.1.0"

/// GRIDSHIELD_ASSERT(cond): a programmer-error check for the hot path.
/// Active unless NDEBUG is defined or GRIDSHIELD_ENABLE_ASSERTS is set to 0. It aborts rather
/// than throws, because hot-path functions are noexcept and a throw would call terminate anyway;
/// aborting with the failed expression and location is the more useful message.
#ifndef GRIDSHIELD_ENABLE_ASSERTS
#ifdef NDEBUG
#define GRIDSHIELD_ENABLE_ASSERTS 0
#else
#define GRIDSHIELD_ENABLE_ASSERTS 1
#endif
#endif

#if GRIDSHIELD_ENABLE_ASSERTS
#define GRIDSHIELD_ASSERT(cond)                                                            \
  do {                                                                                     \
    if (!(cond)) {                                                                         \
      std::fprintf(stderr, "[gridshield] assertion failed: %s (%s:%d)\n", #cond, __FILE__, \
                   __LINE__);                                                              \
      std::abort();                                                                        \
    }                                                                                      \
  } while (0)
#else
#define GRIDSHIELD_ASSERT(cond) ((void)0)
#endif

/// GRIDSHIELD_REALTIME marks functions that must not allocate, block or throw. It expands to
/// clang's [[clang::nonblocking]] where RealtimeSanitizer is available (clang >= 20) and to
/// nothing elsewhere.
#if defined(__clang__) && defined(__has_cpp_attribute)
#if __has_cpp_attribute(clang::nonblocking)
#define GRIDSHIELD_REALTIME [[clang::nonblocking]]
#endif
#endif
#ifndef GRIDSHIELD_REALTIME
#define GRIDSHIELD_REALTIME
#endif
