// NGSIM portal-CSV writer. Lines are built in a byte buffer with std::to_chars and handed to
// the sink in large blocks; no iostream formatting per field.

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>
#include <system_error>

#include "mpdm/common/error.h"
#include "mpdm/common/ngsim.h"

namespace mpdm {

namespace {

constexpr std::size_t kBufferSize = std::size_t{1} << 18;
// Upper bound of a row without its Location: 24 numeric fields of at most 24 characters
// (shortest double form) plus delimiters.
constexpr std::size_t kMaxNumericRow = 24 * 26 + 2;
// And room for a short Location and the line end.
constexpr std::size_t kMaxRow = kMaxNumericRow + 64 + 1;

// Accumulates output and passes it to `Sink` (a callable taking a std::string_view) in blocks.
template <typename Sink>
class BlockWriter {
 public:
  explicit BlockWriter(Sink& sink) : sink_(sink), buffer_(new char[kBufferSize]) {}

  // A pointer with room for `n` bytes; Commit() the bytes actually written.
  char* Reserve(std::size_t n) {
    if (size_ + n > kBufferSize) Flush();
    return buffer_.get() + size_;
  }
  void Commit(char* end) { size_ = static_cast<std::size_t>(end - buffer_.get()); }

  void Append(std::string_view s) {
    if (s.size() > kBufferSize / 2) {
      Flush();
      sink_(s);
      return;
    }
    char* p = Reserve(s.size());
    std::memcpy(p, s.data(), s.size());
    Commit(p + s.size());
  }

  void Flush() {
    if (size_ > 0) sink_(std::string_view(buffer_.get(), size_));
    size_ = 0;
  }

 private:
  Sink& sink_;
  std::unique_ptr<char[]> buffer_;
  std::size_t size_ = 0;
};

char* PutInt(char* p, std::int64_t v) { return std::to_chars(p, p + 24, v).ptr; }

// NGSIM's 3 decimals when they reproduce the value exactly, else the shortest form that does,
// so that ParseNgsim(WriteNgsimCsv(t)) gives back every double of t bit for bit.
char* PutDouble(char* p, double v) {
  if (std::abs(v) < 9.0e12) {
    const double k = std::nearbyint(v * 1000.0);
    // k / 1000.0 is the correctly rounded value of the decimal k/1000 (both operands are exact,
    // |k| < 2^53), the double from_chars reads for it. When that is v, the text is the one
    // std::to_chars(v, fixed, 3) gives, formatted here from the integer k at a fraction of its
    // cost.
    if (k / 1000.0 == v) {
      if (std::signbit(v)) *p++ = '-';
      const auto m = static_cast<std::uint64_t>(std::abs(k));
      p = std::to_chars(p, p + 20, m / 1000).ptr;
      const auto frac = static_cast<unsigned>(m % 1000);
      p[0] = '.';
      p[1] = static_cast<char>('0' + frac / 100);
      p[2] = static_cast<char>('0' + frac / 10 % 10);
      p[3] = static_cast<char>('0' + frac % 10);
      return p + 4;
    }
  }
  return std::to_chars(p, p + 26, v).ptr;
}

bool HasCsvSpecialCharacter(std::string_view s) {
  for (char c : s) {
    if (c == ',' || c == '"' || c == '\n' || c == '\r') return true;
  }
  return !s.empty() &&
         (s.front() == ' ' || s.front() == '\t' || s.back() == ' ' || s.back() == '\t');
}

// The preconditions that make the output readable by ParseNgsim, checked before writing so
// that a bad table leaves no half-written file.
void CheckWritable(const NgsimTable& table) {
  for (const std::string& location : table.locations) {
    if (HasCsvSpecialCharacter(location)) {
      MPDM_CHECK_ARGUMENT(
          false, "table",
          "location '" + location + "' holds a comma, quote, line break or surrounding blank");
    }
  }
  const auto n_locations = static_cast<std::int64_t>(table.locations.size());
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const NgsimRow& r = table.rows[i];
    if (!((r.location >= 0 && r.location < n_locations) || (n_locations == 0 && r.location == 0))) {
      MPDM_CHECK_ARGUMENT(false, "table",
                          "row " + std::to_string(i) + ": location index " +
                              std::to_string(r.location) + " is out of range");
    }
    const double values[] = {r.local_x,       r.local_y,     r.global_x, r.global_y,
                             r.length,        r.width,       r.velocity, r.acceleration,
                             r.space_headway, r.time_headway};
    for (double v : values) {
      if (!std::isfinite(v)) {
        MPDM_CHECK_ARGUMENT(false, "table",
                            "row " + std::to_string(i) + " holds a non-finite value");
      }
    }
  }
}

template <typename Sink>
void WriteCsv(const NgsimTable& table, Sink& sink) {
  BlockWriter<Sink> out(sink);
  std::string header;
  for (int c = 0; c < kNgsimColumnCount; ++c) {
    if (c > 0) header += ',';
    header += NgsimColumnName(static_cast<NgsimColumn>(c));
  }
  header += '\n';
  out.Append(header);

  for (const NgsimRow& r : table.rows) {
    char* p = out.Reserve(kMaxRow);
    p = PutInt(p, r.vehicle_id);
    *p++ = ',';
    p = PutInt(p, r.frame_id);
    *p++ = ',';
    p = PutInt(p, r.total_frames);
    *p++ = ',';
    p = PutInt(p, r.global_time_ms);
    *p++ = ',';
    p = PutDouble(p, r.local_x);
    *p++ = ',';
    p = PutDouble(p, r.local_y);
    *p++ = ',';
    p = PutDouble(p, r.global_x);
    *p++ = ',';
    p = PutDouble(p, r.global_y);
    *p++ = ',';
    p = PutDouble(p, r.length);
    *p++ = ',';
    p = PutDouble(p, r.width);
    *p++ = ',';
    p = PutInt(p, r.vehicle_class);
    *p++ = ',';
    p = PutDouble(p, r.velocity);
    *p++ = ',';
    p = PutDouble(p, r.acceleration);
    *p++ = ',';
    p = PutInt(p, r.lane_id);
    *p++ = ',';
    p = PutInt(p, r.preceding);
    *p++ = ',';
    p = PutInt(p, r.following);
    *p++ = ',';
    p = PutDouble(p, r.space_headway);
    *p++ = ',';
    p = PutDouble(p, r.time_headway);
    *p++ = ',';
    p = PutInt(p, r.o_zone);
    *p++ = ',';
    p = PutInt(p, r.d_zone);
    *p++ = ',';
    p = PutInt(p, r.int_id);
    *p++ = ',';
    p = PutInt(p, r.section_id);
    *p++ = ',';
    p = PutInt(p, r.direction);
    *p++ = ',';
    p = PutInt(p, r.movement);
    *p++ = ',';
    const std::string_view location = table.locations.empty()
                                          ? std::string_view()
                                          : table.locations[static_cast<std::size_t>(r.location)];
    if (location.size() <= 64) {  // the usual case: no second call
      std::memcpy(p, location.data(), location.size());
      p += location.size();
      *p++ = '\n';
      out.Commit(p);
    } else {
      out.Commit(p);
      out.Append(location);
      out.Append("\n");
    }
  }
  out.Flush();
}

std::string ErrnoMessage(int err) { return std::generic_category().message(err); }

// Closes a file descriptor on scope exit unless Close() did, reporting its error.
class OutputFile {
 public:
  explicit OutputFile(int fd) : fd_(fd) {}
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  // Errors of delayed writes (NFS, full disk) surface here.
  int Close() {
    const int rc = ::close(fd_);
    fd_ = -1;
    return rc;
  }

 private:
  int fd_;
};

}  // namespace

void WriteNgsimCsv(const NgsimTable& table, std::ostream& out) {
  auto sink = [&out](std::string_view s) {
    out.write(s.data(), static_cast<std::streamsize>(s.size()));
  };
  CheckWritable(table);
  WriteCsv(table, sink);
}

void WriteNgsimCsvFile(const NgsimTable& table, const std::string& path) {
  CheckWritable(table);
  int fd;
  do {
    fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) throw FileError(path, 0, "cannot open for writing: " + ErrnoMessage(errno));
  OutputFile file(fd);
  auto sink = [fd, &path](std::string_view s) {
    while (!s.empty()) {
      const ssize_t put = ::write(fd, s.data(), s.size());
      if (put < 0) {
        if (errno == EINTR) continue;
        throw FileError(path, 0, "cannot write: " + ErrnoMessage(errno));
      }
      s.remove_prefix(static_cast<std::size_t>(put));
    }
  };
  WriteCsv(table, sink);
  if (file.Close() != 0) throw FileError(path, 0, "cannot write: " + ErrnoMessage(errno));
}

}  // namespace mpdm
