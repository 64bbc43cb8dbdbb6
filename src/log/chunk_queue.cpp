// Chunks unpacked (decompressed, their CRC checked, their messages decoded) on several cores, and
// handed back in file order.
#include <exception>
#include <fmt/format.h>

#include "gyrocal/core/parallel.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

void unpack_chunks(std::vector<ChunkJob>& jobs, const std::string& path, const ChunkDecoder* decode, unsigned threads) {
  std::vector<std::exception_ptr> errors(jobs.size());
  parallel_for(jobs.size(), threads, [&](std::size_t i) {
    ChunkJob& job = jobs[i];
    if (job.kind != JobKind::chunk) return;
    try {
      const Where where{path, job.offset};
      std::vector<std::uint8_t> out;
      if (job.compression == Compression::none)
        out.swap(job.bytes);  // the records as read (a chunk cut short: its whole records)
      else
        decompress(job.compression, job.bytes, job.size, out, where);
      if (job.crc != 0) {
        const std::uint32_t crc = crc32(out.data(), out.size());
        if (crc != job.crc)
          where.fail(
              fmt::format("a corrupt chunk: its records' CRC-32 is {:08x}, the chunk says {:08x}", crc, job.crc));
      }
      job.bytes.swap(out);
      if (decode) (*decode)(job);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

ChunkJob* ChunkQueue::next(const Produce& produce, const ChunkDecoder* decode) {
  if (pos_ < jobs_.size()) return &jobs_[pos_++];
  jobs_.clear();
  pos_ = 0;
  if (ended_) return nullptr;
  const std::size_t most = 2 * std::size_t(thread_count(threads_));
  std::size_t bytes = 0;
  while (jobs_.size() < most && bytes < (std::size_t(64) << 20)) {
    ChunkJob job;
    if (!produce(job)) {
      ended_ = true;
      break;
    }
    bytes += job.kind == JobKind::chunk ? job.size : job.bytes.size();
    jobs_.push_back(std::move(job));
  }
  unpack_chunks(jobs_, path_, decode, threads_);
  if (jobs_.empty()) return nullptr;
  return &jobs_[pos_++];
}

}  // namespace gyrocal::internal
