#include "io/csv_series.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

namespace flexdem::io {

CsvSeries::CsvSeries(const std::string& path, const std::vector<std::string>& columns,
                     int flush_every)
    : path_(path), ncol_(columns.size()), flush_every_(flush_every) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_)
    throw std::runtime_error(fmt::format("cannot write '{}': {}", path, std::strerror(errno)));
  std::string h;
  for (std::size_t k = 0; k < columns.size(); ++k) h += (k ? "," : "") + columns[k];
  h += "\n";
  if (std::fputs(h.c_str(), f_) < 0 || std::fflush(f_) != 0)
    throw std::runtime_error(fmt::format("cannot write '{}': {}", path, std::strerror(errno)));
}

CsvSeries::CsvSeries(const std::string& path, std::size_t ncol, std::int64_t bytes,
                     int flush_every)
    : path_(path), ncol_(ncol), flush_every_(flush_every) {
  truncate_file(path, bytes);
  f_ = std::fopen(path.c_str(), "a");
  if (!f_)
    throw std::runtime_error(fmt::format("cannot append to '{}': {}", path, std::strerror(errno)));
}

std::int64_t CsvSeries::sync() {
  if (std::fflush(f_) != 0)
    throw std::runtime_error(fmt::format("cannot write '{}': {}", path_, std::strerror(errno)));
  pending_ = 0;
  const long pos = std::ftell(f_);
  if (pos < 0) throw std::runtime_error(fmt::format("cannot tell the size of '{}'", path_));
  return pos;
}

void truncate_file(const std::string& path, std::int64_t bytes) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec)
    throw std::runtime_error(fmt::format("cannot resume '{}': {}", path, ec.message()));
  if (static_cast<std::int64_t>(size) < bytes)
    throw std::runtime_error(fmt::format("cannot resume '{}': it holds {} bytes, the checkpoint "
                                         "recorded {}; the file was changed after the checkpoint",
                                         path, size, bytes));
  std::filesystem::resize_file(path, static_cast<std::uintmax_t>(bytes), ec);
  if (ec) throw std::runtime_error(fmt::format("cannot resume '{}': {}", path, ec.message()));
}

CsvSeries::~CsvSeries() {
  if (f_) std::fclose(f_);
}

void CsvSeries::row(const std::vector<double>& v) {
  if (v.size() != ncol_) throw std::logic_error("CsvSeries: row has the wrong number of values");
  std::string line;
  line.reserve(24 * v.size());
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (k) line += ',';
    fmt::format_to(std::back_inserter(line), "{:.17g}", v[k]);
  }
  line += '\n';
  if (std::fputs(line.c_str(), f_) < 0)
    throw std::runtime_error(fmt::format("cannot write '{}': {}", path_, std::strerror(errno)));
  if (++pending_ >= flush_every_) {
    if (std::fflush(f_) != 0)
      throw std::runtime_error(fmt::format("cannot write '{}': {}", path_, std::strerror(errno)));
    pending_ = 0;
  }
}

void CsvSeries::close() {
  if (!f_) return;
  const bool ok = std::fflush(f_) == 0;
  std::fclose(f_);
  f_ = nullptr;
  if (!ok) throw std::runtime_error(fmt::format("cannot write '{}': {}", path_, std::strerror(errno)));
}

}  // namespace flexdem::io
