#pragma once
// Append-only CSV time series with a header row. Rows are flushed every `flush_every` rows (and on
// close) so that a crash loses at most the last interval.
#include <cstdio>
#include <string>
#include <vector>

namespace flexdem::io {

class CsvSeries {
 public:
  CsvSeries(const std::string& path, const std::vector<std::string>& columns,
            int flush_every = 16);
  ~CsvSeries();
  CsvSeries(const CsvSeries&) = delete;
  CsvSeries& operator=(const CsvSeries&) = delete;
  /// Writes one row; values are printed with 17 significant digits (lossless).
  void row(const std::vector<double>& values);
  void close();

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  std::size_t ncol_;
  int flush_every_, pending_ = 0;
};

}  // namespace flexdem::io
