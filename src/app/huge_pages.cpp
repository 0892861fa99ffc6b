#include "app/huge_pages.hpp"

#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

namespace flexdem::app {

namespace {
// The kernel's THP mode, the bracketed word of /sys/kernel/mm/transparent_hugepage/enabled
// ("always [madvise] never"), or "" when it cannot be read.
[[maybe_unused]] std::string thp_mode() {  // (unused under AddressSanitizer)
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  if (!std::getline(in, line)) return "";
  const auto a = line.find('['), b = line.find(']');
  if (a == std::string::npos || b == std::string::npos || b < a) return "";
  return line.substr(a + 1, b - a - 1);
}
}  // namespace

bool huge_pages_advised() {
  const char* t = std::getenv("GLIBC_TUNABLES");
  return t != nullptr && std::strstr(t, "glibc.malloc.hugetlb=1") != nullptr;
}

void restart_with_huge_pages(char** argv) {
#if defined(__SANITIZE_ADDRESS__)
  (void)argv;
  return;
#else
  if (const char* off = std::getenv("FLEXDEM_HUGE_PAGES"); off && std::string(off) == "0") return;
  const char* t = std::getenv("GLIBC_TUNABLES");
  if (t != nullptr && std::strstr(t, "glibc.malloc.hugetlb") != nullptr) return;
  if (thp_mode() != "madvise") return;
  const std::string tunables =
      (t != nullptr && *t != '\0' ? std::string(t) + ":" : std::string()) + "glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
  // execv failed (no /proc, say): go on without; undo the variable so that children do not
  // inherit a setting this process does not have.
  if (t != nullptr) setenv("GLIBC_TUNABLES", t, 1);
  else unsetenv("GLIBC_TUNABLES");
#endif
}

}  // namespace flexdem::app
