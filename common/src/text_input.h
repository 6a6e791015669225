#pragma once
// What the file readers of common/ share (internal, not installed): whole files read plain or
// gzip-compressed, lines of a buffer, and fields quoted safely in messages.

#include <cstddef>
#include <cstring>
#include <string>
#include <string_view>

namespace mpdm {

// The whole content of a file; gzip input (by its magic bytes, whatever the name) is inflated
// through zlib. Throws FileError(path, 0, ...) when it cannot be opened or read, or when the
// gzip stream is corrupt or truncated.
std::string ReadWholeFile(const std::string& path);

// Whether the file starts with the gzip magic bytes. Throws FileError when it cannot be opened.
bool IsGzipFile(const std::string& path);

// The first line of a file (plain or gzip), without its line break; at most `max_bytes`.
// Throws as ReadWholeFile.
std::string ReadFirstLine(const std::string& path, std::size_t max_bytes = 1 << 16);

// ASCII case-insensitive equality (header names, class names, "NaN").
bool EqualsIgnoreCase(std::string_view a, std::string_view b);

// A field shown in a message: at most 40 bytes, non-printable bytes escaped, so that a binary
// file gives a readable one-line error.
std::string Quoted(std::string_view s);

// Iterates over the lines of a buffer; a line excludes its '\n' and a trailing '\r'.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : text_(text) {}

  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    const char* begin = text_.data() + pos_;
    const std::size_t rest = text_.size() - pos_;
    const void* nl = std::memchr(begin, '\n', rest);
    std::size_t len =
        nl != nullptr ? static_cast<std::size_t>(static_cast<const char*>(nl) - begin) : rest;
    pos_ += nl != nullptr ? len + 1 : len;
    ++line_number_;
    if (len > 0 && begin[len - 1] == '\r') --len;
    *line = std::string_view(begin, len);
    return true;
  }

  std::size_t line_number() const { return line_number_; }
  std::size_t position() const { return pos_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_number_ = 0;
};

}  // namespace mpdm
