// Writing logs: CSV rows formatted in blocks on all cores and written in order.
#include <algorithm>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/number_text.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/log/log.hpp"

namespace gyrocal {

void append_csv_header(std::string& out, const std::vector<std::string>& names) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out.push_back(',');
    out += names[i];
  }
  out.push_back('\n');
}

void append_csv_rows(std::string& out, const RateLog& log, std::size_t first, std::size_t last) {
  const std::size_t ncols = log.columns.size();
  for (std::size_t r = first; r < last; ++r) {
    for (std::size_t c = 0; c < ncols; ++c) {
      append_csv_number(out, log.columns[c][r]);
      out.push_back(c + 1 < ncols ? ',' : '\n');
    }
  }
}

LogWriter::LogWriter(const std::string& path,
                     std::vector<std::string> names,
                     const std::string& comment,
                     unsigned threads)
    : file_(path), names_(std::move(names)), threads_(threads) {
  std::string head;
  append_comment(head, comment);
  append_csv_header(head, names_);
  file_.write(head);
}

void LogWriter::write(const RateLog& log) {
  if (log.names != names_) throw Error("LogWriter: a block's columns differ from the file's");
  // Format blocks of rows on the cores allowed, write them in order: the same bytes whatever the
  // thread count.
  const std::size_t rows = log.rows();
  const std::size_t block = 1 << 15;
  const unsigned threads = thread_count(threads_);
  texts_.resize(threads);
  for (std::size_t base = 0; base < rows; base += block * threads) {
    auto format = [&](unsigned k) {
      const std::size_t a = std::min(rows, base + k * block), b = std::min(rows, a + block);
      texts_[k].clear();
      append_csv_rows(texts_[k], log, a, b);
    };
    const std::size_t count = std::min<std::size_t>(threads, (rows - base + block - 1) / block);
    parallel_for(count, threads, [&](std::size_t k) { format(static_cast<unsigned>(k)); });
    for (std::size_t k = 0; k < count; ++k) file_.write(texts_[k]);
  }
  rows_ += rows;
}

void LogWriter::commit() { file_.commit(); }

void write_log(const std::string& path, const RateLog& log, const std::string& comment, unsigned threads) {
  LogWriter writer(path, log.names, comment, threads);
  writer.write(log);
  writer.commit();
}

}  // namespace gyrocal
