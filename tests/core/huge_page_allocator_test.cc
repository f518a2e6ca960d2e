#include "core/huge_page_allocator.h"

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/resource.h>

namespace glint {
namespace {

long MinorFaults() {
  rusage r{};
  getrusage(RUSAGE_SELF, &r);
  return r.ru_minflt;
}

TEST(HugePageAllocator, BlocksAreWholeAlignedHugePages) {
  HugePageAllocator<double> a;
  EXPECT_EQ(HugePageAllocator<double>::MappedBytes(1), size_t{2} << 20);
  EXPECT_EQ(HugePageAllocator<double>::MappedBytes((size_t{2} << 20) / sizeof(double)), size_t{2} << 20);
  EXPECT_EQ(HugePageAllocator<double>::MappedBytes((size_t{2} << 20) / sizeof(double) + 1), size_t{4} << 20);
  double* p = a.allocate(3);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % (size_t{2} << 20), 0u);
  p[0] = 1.0;
  p[2] = 3.0;
  EXPECT_EQ(p[0] + p[2], 4.0);
  a.deallocate(p, 3);
  EXPECT_THROW(a.allocate(0), std::bad_array_new_length);
  EXPECT_THROW(a.allocate(static_cast<size_t>(-1) / 4), std::bad_array_new_length);
}

// A vector that grows through several blocks keeps every element (each growth copies into a new
// mapping and unmaps the old one).
TEST(HugePageAllocator, AGrowingVectorKeepsItsElements) {
  std::vector<int64_t, HugePageAllocator<int64_t>> v;
  for (int64_t i = 0; i < 3'000'000; ++i) v.push_back(i * 7);
  int64_t bad = 0;
  for (int64_t i = 0; i < 3'000'000; ++i) bad += v[static_cast<size_t>(i)] != i * 7 ? 1 : 0;
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(v.data()) % (size_t{2} << 20), 0u);
  v.clear();
  v.shrink_to_fit();
}

// What the allocator is for: writing 16 MiB of a block costs one fault per huge page where the
// kernel has transparent huge pages (printed: whether it has them here is the machine's).
TEST(HugePageAllocator, FaultsWhenWrittenArePrinted) {
  std::string thp;
  std::getline(std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"), thp);
  const size_t n = (size_t{16} << 20) / sizeof(int64_t);
  std::vector<int64_t, HugePageAllocator<int64_t>> huge;
  huge.reserve(n);
  const long f0 = MinorFaults();
  for (size_t i = 0; i < n; ++i) huge.push_back(static_cast<int64_t>(i));
  const long f1 = MinorFaults();
  std::vector<int64_t> plain;
  plain.reserve(n);
  for (size_t i = 0; i < n; ++i) plain.push_back(static_cast<int64_t>(i));
  const long f2 = MinorFaults();
  std::printf("16 MiB written: %ld faults through HugePageAllocator, %ld through std::allocator (THP: %s)\n",
              f1 - f0,
              f2 - f1,
              thp.c_str());
  EXPECT_EQ(huge.back(), plain.back());
}

}  // namespace
}  // namespace glint
