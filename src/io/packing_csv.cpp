#include "io/packing_csv.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include <fmt/format.h>

#include "core/errors.hpp"

namespace flexdem::io {

void read_packing_csv(const std::string& path, double unit, double shell, double density,
                      Particles& out) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) throw InputError(fmt::format("cannot read packing file '{}': {}", path,
                                       std::strerror(errno)));
  char buf[4096];
  std::int64_t line = 0, id = 0;
  while (std::fgets(buf, sizeof buf, f)) {
    ++line;
    std::string text(buf);
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    if (text.empty() || text[0] == '#') continue;
    for (char& ch : text)
      if (ch == ',' || ch == ';' || ch == '\t') ch = ' ';
    std::vector<double> v;
    std::size_t pos = 0;
    bool bad = false;
    while (pos < text.size()) {
      while (pos < text.size() && text[pos] == ' ') ++pos;
      if (pos >= text.size()) break;
      std::size_t end = text.find(' ', pos);
      if (end == std::string::npos) end = text.size();
      double x = 0;
      const auto r = std::from_chars(text.data() + pos, text.data() + end, x);
      if (r.ec != std::errc() || r.ptr != text.data() + end || !std::isfinite(x)) bad = true;
      v.push_back(x);
      pos = end;
    }
    if (bad && line == 1 && id == 0) continue;  // a header line
    if (bad || (v.size() != 4 && v.size() != 5)) {
      std::fclose(f);
      throw InputError(fmt::format("{}:{}: expected 4 or 5 numbers (x, y, z, r[, r_contact]), "
                                   "got '{}'",
                                   path, line, text));
    }
    const double r = v[3] * unit, rc = v.size() == 5 ? v[4] * unit : r + shell;
    if (!(r > 0) || rc < r) {
      std::fclose(f);
      throw InputError(fmt::format("{}:{}: radius {:g} m and contact radius {:g} m must satisfy "
                                   "0 < r <= r_contact",
                                   path, line, r, rc));
    }
    out.add(id++, {v[0] * unit, v[1] * unit, v[2] * unit}, r, rc, density);
  }
  std::fclose(f);
  if (id == 0) throw InputError(fmt::format("packing file '{}' holds no particles", path));
}

}  // namespace flexdem::io
