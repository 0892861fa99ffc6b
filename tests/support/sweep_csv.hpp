#pragma once
// Reads the sweep.csv of a `flexdem sweep` run into one map per case (column name -> text).
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace flexdem::testing {

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t k = 0; k < line.size(); ++k) {
    const char ch = line[k];
    if (quoted) {
      if (ch == '"' && k + 1 < line.size() && line[k + 1] == '"') cur += '"', ++k;
      else if (ch == '"') quoted = false;
      else cur += ch;
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      out.push_back(cur), cur.clear();
    } else {
      cur += ch;
    }
  }
  out.push_back(cur);
  return out;
}

inline std::vector<std::map<std::string, std::string>> read_sweep_csv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::map<std::string, std::string>> rows;
  if (!std::getline(in, line)) return rows;
  const auto head = split_csv_line(line);
  while (std::getline(in, line)) {
    const auto f = split_csv_line(line);
    std::map<std::string, std::string> r;
    for (std::size_t k = 0; k < head.size() && k < f.size(); ++k) r[head[k]] = f[k];
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace flexdem::testing
