#include "text_input.h"

#include <zlib.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <memory>
#include <system_error>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

struct GzCloser {
  void operator()(gzFile f) const { gzclose(f); }
};
using GzFile = std::unique_ptr<std::remove_pointer_t<gzFile>, GzCloser>;

// gzread reads plain files unchanged, so one path serves both forms.
GzFile Open(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (f == nullptr) {
    throw FileError(path, 0, "cannot open: " + std::generic_category().message(errno));
  }
  gzbuffer(f, 1 << 17);
  return GzFile(f);
}

// Reads up to `n` bytes; throws on a stream error (corrupt or truncated gzip data).
std::size_t Read(gzFile f, const std::string& path, char* out, unsigned n) {
  const int got = gzread(f, out, n);
  if (got < 0) {
    int code = 0;
    const char* message = gzerror(f, &code);
    throw FileError(path, 0,
                    std::string("cannot read: ") +
                        (code == Z_ERRNO ? std::generic_category().message(errno) : message));
  }
  // A truncated gzip member reads as a short end of file: zlib reports it only here.
  if (got == 0) {
    int code = 0;
    const char* message = gzerror(f, &code);
    if (code != Z_OK) throw FileError(path, 0, std::string("cannot read: ") + message);
  }
  return static_cast<std::size_t>(got);
}

}  // namespace

std::string ReadWholeFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw FileError(path, 0, "cannot open: " + std::generic_category().message(EISDIR));
  }
  GzFile f = Open(path);
  std::string out;
  constexpr unsigned kChunk = 1 << 20;
  for (;;) {
    const std::size_t at = out.size();
    out.resize(at + kChunk);
    const std::size_t got = Read(f.get(), path, out.data() + at, kChunk);
    out.resize(at + got);
    if (got == 0) break;
  }
  return out;
}

bool IsGzipFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, "cannot open: " + std::generic_category().message(errno));
  unsigned char magic[2] = {0, 0};
  in.read(reinterpret_cast<char*>(magic), 2);
  return in.gcount() == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
}

std::string ReadFirstLine(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw FileError(path, 0, "cannot open: " + std::generic_category().message(EISDIR));
  }
  GzFile f = Open(path);
  std::string out;
  char chunk[4096];
  while (out.size() < max_bytes) {
    const std::size_t got = Read(f.get(), path, chunk, sizeof chunk);
    if (got == 0) break;
    out.append(chunk, got);
    const std::size_t nl = out.find('\n');
    if (nl != std::string::npos) {
      out.resize(nl);
      break;
    }
  }
  if (out.size() > max_bytes) out.resize(max_bytes);
  if (!out.empty() && out.back() == '\r') out.pop_back();
  return out;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

std::string Quoted(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f && c != '\'') {
      out += static_cast<char>(c);
    } else {
      constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  if (s.size() > kMax) out += "...";
  out += "'";
  return out;
}

}  // namespace mpdm
