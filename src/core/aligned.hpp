#pragma once
// 64-byte aligned storage for struct-of-arrays data. Aligned, equally sized blocks make the
// vectorised loops take the same code path for a given element whatever the thread count, which
// is part of how results stay bit-identical between 1 and N threads (ARCHITECTURE.md).
#include <cstddef>
#include <new>
#include <vector>

namespace flexdem {

template <class T, std::size_t Align = 64>
struct AlignedAllocator {
  using value_type = T;
  template <class U>
  struct rebind {
    using other = AlignedAllocator<U, Align>;
  };
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U, Align>&) noexcept {}
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(Align)));
  }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, std::align_val_t(Align)); }
  template <class U>
  bool operator==(const AlignedAllocator<U, Align>&) const noexcept {
    return true;
  }
};

/// A std::vector whose data pointer is 64-byte aligned.
template <class T>
using avec = std::vector<T, AlignedAllocator<T>>;

}  // namespace flexdem
