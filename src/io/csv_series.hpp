#pragma once
// Append-only CSV time series with a header row. Rows are flushed every `flush_every` rows (and on
// close) so that a crash loses at most the last interval.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace flexdem::io {

class CsvSeries {
 public:
  CsvSeries(const std::string& path, const std::vector<std::string>& columns,
            int flush_every = 16);
  /// Resumes a series written earlier: cuts the file back to `bytes` (its size at the
  /// checkpoint; a crash may have left a partial last line after it) and appends from there.
  CsvSeries(const std::string& path, std::size_t ncol, std::int64_t bytes, int flush_every = 16);
  ~CsvSeries();
  /// Flushes and returns the file's size in bytes (what a checkpoint records).
  std::int64_t sync();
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

/// Cuts `path` back to `bytes` (resume of an append-only output). Throws std::runtime_error
/// naming the file when it is shorter than that or cannot be changed.
void truncate_file(const std::string& path, std::int64_t bytes);

}  // namespace flexdem::io
