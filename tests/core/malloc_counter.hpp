#pragma once
// Counts global operator new calls (the counting operators are defined in
// malloc_counter.cpp, linked into core_tests).
#include <atomic>
#include <cstddef>

namespace contact {
namespace testing {
std::size_t allocationCount();
}  // namespace testing
}  // namespace contact
