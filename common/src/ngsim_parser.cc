// NGSIM trajectory-table reader: one pass of std::string_view scanning over the whole buffer,
// std::from_chars for every number, no per-field allocation. Duplicate (location, vehicle,
// frame) keys are found after the pass by a linear order check (NGSIM files are sorted by
// vehicle then frame, or by time then vehicle) and, failing that, a stable LSD radix sort of
// packed 64-bit keys.

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/ngsim.h"
#include "text_input.h"

namespace mpdm {

namespace {

constexpr std::array<std::string_view, kNgsimColumnCount> kColumnNames = {
    "Vehicle_ID", "Frame_ID",  "Total_Frames",  "Global_Time",  "Local_X", "Local_Y", "Global_X",
    "Global_Y",   "v_Length",  "v_Width",       "v_Class",      "v_Vel",   "v_Acc",   "Lane_ID",
    "Preceding",  "Following", "Space_Headway", "Time_Headway", "O_Zone",  "D_Zone",  "Int_ID",
    "Section_ID", "Direction", "Movement",      "Location"};

// Header names are compared after lower-casing and dropping '_', ' ', '-' and '.', so
// "Vehicle_ID", "vehicle id" and "VEHICLE-ID" are the same column.
struct Alias {
  std::string_view normalized;
  NgsimColumn column;
};
constexpr Alias kAliases[] = {
    {"vehicleid", NgsimColumn::kVehicleId},
    {"vehid", NgsimColumn::kVehicleId},
    {"frameid", NgsimColumn::kFrameId},
    {"frame", NgsimColumn::kFrameId},
    {"totalframes", NgsimColumn::kTotalFrames},
    {"globaltime", NgsimColumn::kGlobalTime},
    {"localx", NgsimColumn::kLocalX},
    {"localy", NgsimColumn::kLocalY},
    {"globalx", NgsimColumn::kGlobalX},
    {"globaly", NgsimColumn::kGlobalY},
    {"vlength", NgsimColumn::kLength},
    {"vehiclelength", NgsimColumn::kLength},
    {"length", NgsimColumn::kLength},
    {"vwidth", NgsimColumn::kWidth},
    {"vehiclewidth", NgsimColumn::kWidth},
    {"width", NgsimColumn::kWidth},
    {"vclass", NgsimColumn::kClass},
    {"vehicleclass", NgsimColumn::kClass},
    {"class", NgsimColumn::kClass},
    {"vvel", NgsimColumn::kVelocity},
    {"vehiclevelocity", NgsimColumn::kVelocity},
    {"velocity", NgsimColumn::kVelocity},
    {"vacc", NgsimColumn::kAcceleration},
    {"vehicleacceleration", NgsimColumn::kAcceleration},
    {"acceleration", NgsimColumn::kAcceleration},
    {"laneid", NgsimColumn::kLaneId},
    {"lane", NgsimColumn::kLaneId},
    {"preceding", NgsimColumn::kPreceding},
    {"preceeding", NgsimColumn::kPreceding},  // a common misspelling in NGSIM derivatives
    {"precedingvehicle", NgsimColumn::kPreceding},
    {"following", NgsimColumn::kFollowing},
    {"followingvehicle", NgsimColumn::kFollowing},
    {"spaceheadway", NgsimColumn::kSpaceHeadway},
    {"spacehdwy", NgsimColumn::kSpaceHeadway},  // the I-80 data dictionary's spelling
    {"timeheadway", NgsimColumn::kTimeHeadway},
    {"timehdwy", NgsimColumn::kTimeHeadway},
    {"ozone", NgsimColumn::kOZone},
    {"dzone", NgsimColumn::kDZone},
    {"intid", NgsimColumn::kIntId},
    {"sectionid", NgsimColumn::kSectionId},
    {"direction", NgsimColumn::kDirection},
    {"movement", NgsimColumn::kMovement},
    {"location", NgsimColumn::kLocation},
};

constexpr NgsimColumn kRequired[] = {NgsimColumn::kVehicleId, NgsimColumn::kFrameId,
                                     NgsimColumn::kLocalX, NgsimColumn::kLocalY};

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool IsAsciiLetter(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }

// Removes one pair of surrounding double quotes ("us-101" -> us-101).
std::string_view Unquote(std::string_view s) {
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') return s.substr(1, s.size() - 2);
  return s;
}

bool IsBlankLine(std::string_view line) {
  for (char c : line) {
    if (!IsSpace(c)) return false;
  }
  return true;
}

// Missing values as the portal (empty), R ("NA") and pandas ("NaN") write them.
bool IsMissingValue(std::string_view s) {
  return s.empty() || EqualsIgnoreCase(s, "NA") || EqualsIgnoreCase(s, "N/A") ||
         EqualsIgnoreCase(s, "NaN") || EqualsIgnoreCase(s, "null");
}

std::string ColumnPrefix(NgsimColumn c) {
  return "column " + std::string(kColumnNames[static_cast<int>(c)]) + ": ";
}

std::string NormalizeHeaderName(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  for (char c : name) {
    if (c == '_' || c == ' ' || c == '-' || c == '.') continue;
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    out += c;
  }
  return out;
}

bool LookUpColumn(std::string_view name, NgsimColumn* column) {
  const std::string normalized = NormalizeHeaderName(name);
  for (const Alias& a : kAliases) {
    if (a.normalized == normalized) {
      *column = a.column;
      return true;
    }
  }
  return false;
}

// Splits a line into fields: at commas (each field trimmed) or at runs of blanks.
template <bool kComma>
class FieldCursor {
 public:
  explicit FieldCursor(std::string_view line) : p_(line.data()), end_(line.data() + line.size()) {
    if constexpr (!kComma) SkipSpaces();
  }

  // False when the line has no more fields.
  bool Next(std::string_view* field) {
    if constexpr (kComma) {
      if (done_) return false;
      const char* b = p_;
      const char* e = p_;
      while (e < end_ && *e != ',') ++e;
      if (e == end_) {
        done_ = true;
        p_ = e;
      } else {
        p_ = e + 1;
      }
      while (b < e && IsSpace(*b)) ++b;
      while (e > b && IsSpace(e[-1])) --e;
      if (e - b >= 2 && *b == '"' && e[-1] == '"') {
        ++b;
        --e;
      }
      *field = std::string_view(b, static_cast<std::size_t>(e - b));
      return true;
    } else {
      if (p_ == end_) return false;
      const char* b = p_;
      while (p_ < end_ && !IsSpace(*p_)) ++p_;
      *field = Unquote(std::string_view(b, static_cast<std::size_t>(p_ - b)));
      SkipSpaces();
      return true;
    }
  }

 private:
  void SkipSpaces() {
    while (p_ < end_ && IsSpace(*p_)) ++p_;
  }

  const char* p_;
  const char* end_;
  bool done_ = false;
};

template <bool kComma>
std::size_t CountFields(std::string_view line) {
  FieldCursor<kComma> cursor(line);
  std::string_view field;
  std::size_t n = 0;
  while (cursor.Next(&field)) ++n;
  return n;
}

std::size_t CountFieldsOf(std::string_view line, bool comma) {
  return comma ? CountFields<true>(line) : CountFields<false>(line);
}

bool ParsesAsNumber(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double v;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ptr == s.data() + s.size() && ec != std::errc::invalid_argument && !s.empty();
}

// The header decision: a first line with a letter in a field that is not a number (an
// exponent or "nan" is not a header).
bool LooksLikeHeader(std::string_view line, bool comma) {
  if (std::none_of(line.begin(), line.end(), IsAsciiLetter)) return false;
  std::string_view field;
  if (comma) {
    FieldCursor<true> cursor(line);
    while (cursor.Next(&field)) {
      if (!ParsesAsNumber(field)) return true;
    }
  } else {
    FieldCursor<false> cursor(line);
    while (cursor.Next(&field)) {
      if (!ParsesAsNumber(field)) return true;
    }
  }
  return false;
}

// Writing the rows of a full period touches 200 MB of fresh memory; with 4 KiB pages the page
// faults cost about as much as the parsing. Transparent huge pages, where the kernel offers them
// on request, cut that by 512. Only a hint: nothing changes where they are unavailable.
void AdviseHugePages(void* data, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
  if (bytes < 4 * kHugePage) return;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHugePage - 1) & ~(kHugePage - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHugePage - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

class Parser {
 public:
  Parser(std::string_view text, std::string_view source, const NgsimReadOptions& options)
      : text_(text), source_(source), options_(options) {}

  NgsimTable Run() {
    table_.source = std::string(source_);
    // A UTF-8 byte order mark is not part of the first field.
    std::string_view body = text_;
    if (body.size() >= 3 && body.substr(0, 3) == "\xEF\xBB\xBF") body.remove_prefix(3);

    LineCursor lines(body);
    std::string_view first;
    bool found = false;
    while (lines.Next(&first)) {
      if (!IsBlankLine(first)) {
        found = true;
        break;
      }
    }
    if (!found) throw FileError(table_.source, 0, "empty file");
    line_ = lines.line_number();

    comma_ = first.find(',') != std::string_view::npos;
    const bool header = LooksLikeHeader(first, comma_);
    if (header) {
      ParseHeader(first);
    } else {
      for (int i = 0; i < kNgsimCoreColumnCount; ++i) {
        columns_.push_back(static_cast<NgsimColumn>(i));
        table_.present[i] = true;
      }
      const std::size_t n = CountFieldsOf(first, comma_);
      if (n != columns_.size()) {
        Fail("not an NGSIM trajectory table: expected " + std::to_string(columns_.size()) +
             " fields, found " + std::to_string(n));
      }
    }

    // With a Location column the default is interned only when a row lacks a value.
    if (!table_.Has(NgsimColumn::kLocation)) default_location_ = Intern(options_.default_location);
    ReserveRows(body, first, header, lines);
    BuildSpecs();
    if (!header) ParseLine(first);
    const char* p = body.data() + lines.position();
    const char* end = body.data() + body.size();
    line_ = lines.line_number();
    if (comma_) {
      ParseBody<true>(p, end);
    } else {
      ParseBody<false>(p, end);
    }
    CheckDuplicates(body, header);
    return std::move(table_);
  }

 private:
  [[noreturn]] void Fail(std::string reason) const {
    throw FileError(table_.source, line_, std::move(reason));
  }

  void ParseHeader(std::string_view line) {
    std::array<int, kNgsimColumnCount> field_of{};
    field_of.fill(-1);
    std::vector<std::string_view> names;
    {
      std::string_view name;
      if (comma_) {
        FieldCursor<true> cursor(line);
        while (cursor.Next(&name)) names.push_back(name);
      } else {
        FieldCursor<false> cursor(line);
        while (cursor.Next(&name)) names.push_back(name);
      }
    }
    std::array<bool, kNgsimColumnCount> named{};
    const std::string_view* unknown = nullptr;
    for (const std::string_view& name : names) {
      NgsimColumn c;
      if (LookUpColumn(name, &c)) {
        named[static_cast<int>(c)] = true;
      } else if (unknown == nullptr) {
        unknown = &name;
      }
    }
    const bool has_required =
        std::all_of(std::begin(kRequired), std::end(kRequired),
                    [&named](NgsimColumn c) { return named[static_cast<int>(c)]; });
    if (unknown != nullptr) {
      // Without the required columns as well, this is some other table, not a variant.
      Fail(std::string(has_required ? "" : "not an NGSIM trajectory table: ") + "unknown column " +
           Quoted(*unknown));
    }
    for (std::size_t i = 0; i < names.size(); ++i) {
      NgsimColumn c = NgsimColumn::kCount;
      LookUpColumn(names[i], &c);
      const int ci = static_cast<int>(c);
      if (field_of[ci] >= 0) {
        Fail("duplicate column " + Quoted(names[i]) + " (the same as field " +
             std::to_string(field_of[ci] + 1) + ", " + std::string(kColumnNames[ci]) + ")");
      }
      field_of[ci] = static_cast<int>(i);
      columns_.push_back(c);
      table_.present[ci] = true;
    }
    for (NgsimColumn c : kRequired) {
      if (!table_.Has(c)) {
        Fail("missing required column " + std::string(kColumnNames[static_cast<int>(c)]));
      }
    }
  }

  // Rows are large (a million take 200 MB), so a reallocation is costly: reserve from the mean
  // length of the first data lines. Reserved memory that is never written costs nothing.
  void ReserveRows(std::string_view body, std::string_view first, bool header, LineCursor lines) {
    std::size_t sampled = 0, bytes = 0;
    if (!header) {
      sampled = 1;
      bytes = first.size() + 1;
    }
    std::string_view line;
    while (sampled < 64 && lines.Next(&line)) {
      ++sampled;
      bytes += line.size() + 1;
    }
    if (sampled == 0) return;
    const std::size_t mean = std::max<std::size_t>(bytes / sampled, 1);
    const std::size_t estimate = body.size() / mean;
    const std::size_t cap = body.size() / 8 + 1;  // a row has at least 4 fields
    table_.rows.reserve(std::min(estimate + estimate / 8 + 16, cap));
    AdviseHugePages(table_.rows.data(), table_.rows.capacity() * sizeof(NgsimRow));
  }

  // How the fast path stores a field: the kind of value and the member that receives it.
  enum class Kind : std::uint8_t { kInt64, kInt32, kDouble, kOptionalInt32, kLocation };
  struct FieldSpec {
    Kind kind = Kind::kDouble;
    double NgsimRow::*as_double = nullptr;
    std::int64_t NgsimRow::*as_int64 = nullptr;
    std::int32_t NgsimRow::*as_int32 = nullptr;
  };

  static FieldSpec SpecOf(NgsimColumn c) {
    FieldSpec f;
    const auto d = [&f](double NgsimRow::*m) {
      f.kind = Kind::kDouble;
      f.as_double = m;
    };
    const auto i64 = [&f](std::int64_t NgsimRow::*m) {
      f.kind = Kind::kInt64;
      f.as_int64 = m;
    };
    const auto i32 = [&f](std::int32_t NgsimRow::*m, Kind kind = Kind::kInt32) {
      f.kind = kind;
      f.as_int32 = m;
    };
    switch (c) {
      case NgsimColumn::kVehicleId:
        i64(&NgsimRow::vehicle_id);
        break;
      case NgsimColumn::kFrameId:
        i64(&NgsimRow::frame_id);
        break;
      case NgsimColumn::kTotalFrames:
        i32(&NgsimRow::total_frames);
        break;
      case NgsimColumn::kGlobalTime:
        i64(&NgsimRow::global_time_ms);
        break;
      case NgsimColumn::kLocalX:
        d(&NgsimRow::local_x);
        break;
      case NgsimColumn::kLocalY:
        d(&NgsimRow::local_y);
        break;
      case NgsimColumn::kGlobalX:
        d(&NgsimRow::global_x);
        break;
      case NgsimColumn::kGlobalY:
        d(&NgsimRow::global_y);
        break;
      case NgsimColumn::kLength:
        d(&NgsimRow::length);
        break;
      case NgsimColumn::kWidth:
        d(&NgsimRow::width);
        break;
      case NgsimColumn::kClass:
        i32(&NgsimRow::vehicle_class);
        break;
      case NgsimColumn::kVelocity:
        d(&NgsimRow::velocity);
        break;
      case NgsimColumn::kAcceleration:
        d(&NgsimRow::acceleration);
        break;
      case NgsimColumn::kLaneId:
        i32(&NgsimRow::lane_id);
        break;
      case NgsimColumn::kPreceding:
        i64(&NgsimRow::preceding);
        break;
      case NgsimColumn::kFollowing:
        i64(&NgsimRow::following);
        break;
      case NgsimColumn::kSpaceHeadway:
        d(&NgsimRow::space_headway);
        break;
      case NgsimColumn::kTimeHeadway:
        d(&NgsimRow::time_headway);
        break;
      case NgsimColumn::kOZone:
        i32(&NgsimRow::o_zone, Kind::kOptionalInt32);
        break;
      case NgsimColumn::kDZone:
        i32(&NgsimRow::d_zone, Kind::kOptionalInt32);
        break;
      case NgsimColumn::kIntId:
        i32(&NgsimRow::int_id, Kind::kOptionalInt32);
        break;
      case NgsimColumn::kSectionId:
        i32(&NgsimRow::section_id, Kind::kOptionalInt32);
        break;
      case NgsimColumn::kDirection:
        i32(&NgsimRow::direction, Kind::kOptionalInt32);
        break;
      case NgsimColumn::kMovement:
        i32(&NgsimRow::movement, Kind::kOptionalInt32);
        break;
      case NgsimColumn::kLocation:
      case NgsimColumn::kCount:
        f.kind = Kind::kLocation;
        break;
    }
    return f;
  }

  void BuildSpecs() {
    specs_.clear();
    for (NgsimColumn c : columns_) specs_.push_back(SpecOf(c));
  }

  // The data lines from `p`: each goes through FastRow, and through ParseLine (blank lines,
  // quotes, padding, "12.0" integers, every error) when FastRow declines it.
  template <bool kComma>
  void ParseBody(const char* p, const char* end) {
    while (p < end) {
      ++line_;
      const char* next = FastRow<kComma>(p, end);
      if (next == nullptr) next = SlowRow(p, end);
      p = next;
    }
  }

  template <bool kComma>
  static bool IsDelimiter(char c) {
    if constexpr (kComma) {
      return c == ',';
    } else {
      return c == ' ' || c == '\t';
    }
  }

  // One well-formed line, parsed without first finding its end; returns the start of the next
  // line, or nullptr (and adds no row) for anything irregular. It accepts only lines that
  // ParseLine reads to the same values.
  template <bool kComma>
  const char* FastRow(const char* p, const char* end) {
    NgsimRow& row = table_.rows.emplace_back();
    row.location = std::max(default_location_, 0);
    const char* q = p;
    if constexpr (!kComma) {
      while (q < end && IsDelimiter<false>(*q)) ++q;
    }
    const std::size_t n = specs_.size();
    for (std::size_t i = 0; i < n; ++i) {
      const FieldSpec& f = specs_[i];
      const char* e = q;
      switch (f.kind) {
        case Kind::kDouble: {
          double v;
          const auto r = std::from_chars(q, end, v);
          if (r.ec != std::errc() || !std::isfinite(v)) return Decline();
          row.*f.as_double = v;
          e = r.ptr;
          break;
        }
        case Kind::kInt64: {
          std::int64_t v;
          const auto r = std::from_chars(q, end, v);
          if (r.ec != std::errc()) return Decline();
          row.*f.as_int64 = v;
          e = r.ptr;
          break;
        }
        case Kind::kOptionalInt32:
          if (q == end || IsDelimiter<kComma>(*q) || *q == '\n' || *q == '\r') {
            row.*f.as_int32 = 0;
            break;
          }
          if (end - q >= 2 && q[0] == 'N' && q[1] == 'A') {
            row.*f.as_int32 = 0;
            e = q + 2;
            break;
          }
          [[fallthrough]];
        case Kind::kInt32: {
          std::int32_t v;
          const auto r = std::from_chars(q, end, v);
          if (r.ec != std::errc()) return Decline();
          row.*f.as_int32 = v;
          e = r.ptr;
          break;
        }
        case Kind::kLocation: {
          // Stops at any blank too: blanks inside a value, like missing values (NA, NaN,
          // null) and quotes, are ParseLine's.
          while (e < end && !IsDelimiter<kComma>(*e) && *e != '\n' && !IsSpace(*e)) ++e;
          if (e == q || *q == '"' || *q == 'N' || *q == 'n') return Decline();
          row.location = InternCached(std::string_view(q, static_cast<std::size_t>(e - q)));
          break;
        }
      }
      if (i + 1 < n) {
        if (e == end || !IsDelimiter<kComma>(*e)) return Decline();
        q = e + 1;
        if constexpr (!kComma) {
          while (q < end && IsDelimiter<false>(*q)) ++q;
        }
      } else {
        while (e < end && (*e == ' ' || *e == '\t' || *e == '\r')) ++e;
        if (e == end) return end;
        if (*e == '\n') return e + 1;
        return Decline();
      }
    }
    return Decline();  // no columns: cannot happen, a header has the required ones
  }

  const char* Decline() {
    table_.rows.pop_back();
    return nullptr;
  }

  // A line FastRow declined: blank, or parsed field by field with full diagnostics.
  const char* SlowRow(const char* p, const char* end) {
    const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
    const char* line_end = nl != nullptr ? static_cast<const char*>(nl) : end;
    std::string_view line(p, static_cast<std::size_t>(line_end - p));
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (!IsBlankLine(line)) ParseLine(line);
    return nl != nullptr ? line_end + 1 : end;
  }

  void ParseLine(std::string_view line) {
    NgsimRow& row = table_.rows.emplace_back();
    row.location = std::max(default_location_, 0);  // set from the field when there is one
    const std::size_t n = columns_.size();
    std::string_view field;
    std::size_t i = 0;
    if (comma_) {
      FieldCursor<true> cursor(line);
      for (; i < n && cursor.Next(&field); ++i) Store(row, columns_[i], field);
      if (i == n && !cursor.Next(&field)) return;
    } else {
      FieldCursor<false> cursor(line);
      for (; i < n && cursor.Next(&field); ++i) Store(row, columns_[i], field);
      if (i == n && !cursor.Next(&field)) return;
    }
    Fail("expected " + std::to_string(n) + " fields, found " +
         std::to_string(CountFieldsOf(line, comma_)));
  }

  void Store(NgsimRow& row, NgsimColumn c, std::string_view s) {
    switch (c) {
      case NgsimColumn::kVehicleId:
        row.vehicle_id = ParseInt64(c, s);
        break;
      case NgsimColumn::kFrameId:
        row.frame_id = ParseInt64(c, s);
        break;
      case NgsimColumn::kTotalFrames:
        row.total_frames = ParseInt32(c, s);
        break;
      case NgsimColumn::kGlobalTime:
        row.global_time_ms = ParseInt64(c, s);
        break;
      case NgsimColumn::kLocalX:
        row.local_x = ParseDouble(c, s);
        break;
      case NgsimColumn::kLocalY:
        row.local_y = ParseDouble(c, s);
        break;
      case NgsimColumn::kGlobalX:
        row.global_x = ParseDouble(c, s);
        break;
      case NgsimColumn::kGlobalY:
        row.global_y = ParseDouble(c, s);
        break;
      case NgsimColumn::kLength:
        row.length = ParseDouble(c, s);
        break;
      case NgsimColumn::kWidth:
        row.width = ParseDouble(c, s);
        break;
      case NgsimColumn::kClass:
        row.vehicle_class = ParseInt32(c, s);
        break;
      case NgsimColumn::kVelocity:
        row.velocity = ParseDouble(c, s);
        break;
      case NgsimColumn::kAcceleration:
        row.acceleration = ParseDouble(c, s);
        break;
      case NgsimColumn::kLaneId:
        row.lane_id = ParseInt32(c, s);
        break;
      case NgsimColumn::kPreceding:
        row.preceding = ParseInt64(c, s);
        break;
      case NgsimColumn::kFollowing:
        row.following = ParseInt64(c, s);
        break;
      case NgsimColumn::kSpaceHeadway:
        row.space_headway = ParseDouble(c, s);
        break;
      case NgsimColumn::kTimeHeadway:
        row.time_headway = ParseDouble(c, s);
        break;
      case NgsimColumn::kOZone:
        row.o_zone = ParseOptionalInt32(c, s);
        break;
      case NgsimColumn::kDZone:
        row.d_zone = ParseOptionalInt32(c, s);
        break;
      case NgsimColumn::kIntId:
        row.int_id = ParseOptionalInt32(c, s);
        break;
      case NgsimColumn::kSectionId:
        row.section_id = ParseOptionalInt32(c, s);
        break;
      case NgsimColumn::kDirection:
        row.direction = ParseOptionalInt32(c, s);
        break;
      case NgsimColumn::kMovement:
        row.movement = ParseOptionalInt32(c, s);
        break;
      case NgsimColumn::kLocation:
        row.location = IsMissingValue(s) ? DefaultLocation() : InternCached(s);
        break;
      case NgsimColumn::kCount:
        break;
    }
  }

  static std::string_view SkipPlus(std::string_view s) {
    if (s.size() >= 2 && s[0] == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
    return s;
  }

  double ParseDouble(NgsimColumn c, std::string_view s) const {
    s = SkipPlus(s);
    double v;
    const char* end = s.data() + s.size();
    const auto [ptr, ec] = std::from_chars(s.data(), end, v);
    if (ec == std::errc() && ptr == end && std::isfinite(v)) [[likely]] {
      return v;
    }
    FailNumber(c, s);
  }

  std::int64_t ParseInt64(NgsimColumn c, std::string_view s) const {
    s = SkipPlus(s);
    std::int64_t v;
    const char* end = s.data() + s.size();
    const auto [ptr, ec] = std::from_chars(s.data(), end, v);
    if (ec == std::errc() && ptr == end) [[likely]] {
      return v;
    }
    return ParseIntSlow(c, s);
  }

  std::int32_t ParseInt32(NgsimColumn c, std::string_view s) const {
    const std::int64_t v = ParseInt64(c, s);
    if (v < std::numeric_limits<std::int32_t>::min() ||
        v > std::numeric_limits<std::int32_t>::max()) {
      Fail(ColumnPrefix(c) + Quoted(s) + " is out of range");
    }
    return static_cast<std::int32_t>(v);
  }

  std::int32_t ParseOptionalInt32(NgsimColumn c, std::string_view s) const {
    if (IsMissingValue(s)) return 0;
    return ParseInt32(c, s);
  }

  // Integers written as numbers with an integral value ("12.0", "1.2e3") are accepted; the
  // value must then be exact in a double.
  [[gnu::noinline]] std::int64_t ParseIntSlow(NgsimColumn c, std::string_view s) const {
    double v;
    const char* end = s.data() + s.size();
    const auto [ptr, ec] = std::from_chars(s.data(), end, v);
    if (s.empty() || ec == std::errc::invalid_argument || ptr != end) FailNumber(c, s);
    if (ec == std::errc() && !std::isfinite(v)) Fail(ColumnPrefix(c) + "non-finite value");
    if (ec == std::errc::result_out_of_range || std::abs(v) > 9007199254740992.0) {
      Fail(ColumnPrefix(c) + Quoted(s) + " is out of range");
    }
    if (v != std::trunc(v)) {
      Fail(ColumnPrefix(c) + Quoted(s) + " is not an integer");
    }
    return static_cast<std::int64_t>(v);
  }

  [[noreturn, gnu::noinline]] void FailNumber(NgsimColumn c, std::string_view s) const {
    if (s.empty()) Fail(ColumnPrefix(c) + "empty field");
    double v;
    const char* end = s.data() + s.size();
    const auto [ptr, ec] = std::from_chars(s.data(), end, v);
    if (ec == std::errc::invalid_argument || ptr != end) {
      Fail(ColumnPrefix(c) + Quoted(s) + " is not a number");
    }
    if (ec == std::errc::result_out_of_range)
      Fail(ColumnPrefix(c) + Quoted(s) + " is out of range");
    Fail(ColumnPrefix(c) + "non-finite value");
  }

  std::int32_t DefaultLocation() {
    if (default_location_ < 0) default_location_ = Intern(options_.default_location);
    return default_location_;
  }

  // Consecutive rows nearly always share their location: compare with the previous value (a
  // view into the input) before the map.
  std::int32_t InternCached(std::string_view s) {
    if (s.size() == last_location_text_.size() &&
        std::memcmp(s.data(), last_location_text_.data(), s.size()) == 0 && last_location_ >= 0) {
      return last_location_;
    }
    last_location_text_ = s;
    last_location_ = Intern(s);
    return last_location_;
  }

  // Keys are views into the input or the options, both alive for the whole parse.
  std::int32_t Intern(std::string_view s) {
    const auto [it, inserted] =
        location_index_.try_emplace(s, static_cast<std::int32_t>(table_.locations.size()));
    if (inserted) table_.locations.emplace_back(s);
    return it->second;
  }

  void CheckDuplicates(std::string_view body, bool header);
  std::size_t LineOfRow(std::string_view body, bool header, std::size_t row) const;

  std::string_view text_;
  std::string_view source_;
  const NgsimReadOptions& options_;
  NgsimTable table_;
  std::vector<NgsimColumn> columns_;  // column of each field
  std::vector<FieldSpec> specs_;      // and how FastRow stores it
  bool comma_ = false;
  std::size_t line_ = 0;                // 1-based line being parsed
  std::int32_t default_location_ = -1;  // index in table_.locations, -1 until interned
  std::unordered_map<std::string_view, std::int32_t> location_index_;
  std::string_view last_location_text_;
  std::int32_t last_location_ = -1;
};

// The physical line of a row, found again by scanning: every non-blank line after the header
// gave one row. Only called to report an error.
std::size_t Parser::LineOfRow(std::string_view body, bool header, std::size_t row) const {
  LineCursor lines(body);
  std::string_view line;
  bool header_seen = !header;
  std::size_t k = 0;
  while (lines.Next(&line)) {
    if (IsBlankLine(line)) continue;
    if (!header_seen) {
      header_seen = true;
      continue;
    }
    if (k++ == row) return lines.line_number();
  }
  return 0;
}

int BitWidth(std::uint64_t range) {
  int bits = 0;
  while (bits < 64 && (range >> bits) != 0) ++bits;
  return bits;
}

void Parser::CheckDuplicates(std::string_view body, bool header) {
  const std::vector<NgsimRow>& rows = table_.rows;
  const std::size_t n = rows.size();
  if (n < 2) return;

  // Fast path: rows strictly increasing by (location, vehicle, frame) or by (location, frame,
  // vehicle) are all distinct.
  {
    bool by_vehicle = true, by_frame = true;
    for (std::size_t i = 1; i < n && (by_vehicle || by_frame); ++i) {
      const NgsimRow& a = rows[i - 1];
      const NgsimRow& b = rows[i];
      by_vehicle = by_vehicle && std::tie(a.location, a.vehicle_id, a.frame_id) <
                                     std::tie(b.location, b.vehicle_id, b.frame_id);
      by_frame = by_frame && std::tie(a.location, a.frame_id, a.vehicle_id) <
                                 std::tie(b.location, b.frame_id, b.vehicle_id);
    }
    if (by_vehicle || by_frame) return;
  }

  // Pairs (i, j), i < j, of rows with the same key; the reported one is that with the smallest j.
  std::size_t first = 0, second = std::numeric_limits<std::size_t>::max();

  std::int64_t vmin = rows[0].vehicle_id, vmax = vmin, fmin = rows[0].frame_id, fmax = fmin;
  std::int32_t lmax = 0;
  for (const NgsimRow& r : rows) {
    vmin = std::min(vmin, r.vehicle_id);
    vmax = std::max(vmax, r.vehicle_id);
    fmin = std::min(fmin, r.frame_id);
    fmax = std::max(fmax, r.frame_id);
    lmax = std::max(lmax, r.location);
  }
  const auto range = [](std::int64_t lo, std::int64_t hi) {
    return static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
  };
  const int index_bits = BitWidth(n - 1);
  const int frame_bits = BitWidth(range(fmin, fmax));
  const int vehicle_bits = BitWidth(range(vmin, vmax));
  const int location_bits = BitWidth(static_cast<std::uint64_t>(lmax));
  const int key_bits = frame_bits + vehicle_bits + location_bits;

  if (key_bits + index_bits <= 64) {
    // Packed (location, vehicle, frame, row index); a stable LSD radix sort over the key bits
    // keeps the rows of one key in file order.
    std::vector<std::uint64_t> keys(n), scratch(n);
    for (std::size_t i = 0; i < n; ++i) {
      const NgsimRow& r = rows[i];
      std::uint64_t k = static_cast<std::uint64_t>(r.location);
      if (vehicle_bits > 0) k = (k << vehicle_bits) | range(vmin, r.vehicle_id);
      if (frame_bits > 0) k = (k << frame_bits) | range(fmin, r.frame_id);
      keys[i] = (k << index_bits) | i;
    }
    constexpr int kDigitBits = 11;
    constexpr std::size_t kBuckets = std::size_t{1} << kDigitBits;
    std::vector<std::size_t> count(kBuckets);
    for (int shift = index_bits; shift < index_bits + key_bits; shift += kDigitBits) {
      std::fill(count.begin(), count.end(), 0);
      for (std::uint64_t k : keys) ++count[(k >> shift) & (kBuckets - 1)];
      std::size_t sum = 0;
      for (std::size_t& c : count) {
        const std::size_t t = c;
        c = sum;
        sum += t;
      }
      for (std::uint64_t k : keys) scratch[count[(k >> shift) & (kBuckets - 1)]++] = k;
      keys.swap(scratch);
    }
    const std::uint64_t index_mask = (std::uint64_t{1} << index_bits) - 1;  // 1 <= bits < 64
    for (std::size_t i = 1; i < n; ++i) {
      if ((keys[i] >> index_bits) == (keys[i - 1] >> index_bits)) {
        // Only the first pair of each run matters: later members have larger indices.
        const bool run_start = i < 2 || (keys[i - 1] >> index_bits) != (keys[i - 2] >> index_bits);
        const std::size_t j = keys[i] & index_mask;
        if (run_start && j < second) {
          second = j;
          first = keys[i - 1] & index_mask;
        }
      }
    }
  } else {
    // Keys too wide to pack (vehicle IDs spread over the whole int64 range): plain sort.
    std::vector<std::size_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
    const auto key = [&rows](std::size_t i) {
      return std::make_tuple(rows[i].location, rows[i].vehicle_id, rows[i].frame_id, i);
    };
    std::sort(order.begin(), order.end(),
              [&key](std::size_t a, std::size_t b) { return key(a) < key(b); });
    for (std::size_t i = 1; i < n; ++i) {
      const NgsimRow& a = rows[order[i - 1]];
      const NgsimRow& b = rows[order[i]];
      if (a.location == b.location && a.vehicle_id == b.vehicle_id && a.frame_id == b.frame_id &&
          order[i] < second) {
        second = order[i];
        first = order[i - 1];
      }
    }
  }
  if (second == std::numeric_limits<std::size_t>::max()) return;
  line_ = LineOfRow(body, header, second);
  Fail("duplicate row for vehicle " + std::to_string(rows[second].vehicle_id) + " frame " +
       std::to_string(rows[second].frame_id) + " (first at line " +
       std::to_string(LineOfRow(body, header, first)) + ")");
}

// Closes a file descriptor on scope exit.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() { ::close(fd_); }
  int get() const { return fd_; }

 private:
  int fd_;
};

// Unmaps a read-only mapping on scope exit.
class Mapping {
 public:
  Mapping(void* data, std::size_t size) : data_(data), size_(size) {}
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  ~Mapping() { ::munmap(data_, size_); }
  std::string_view view() const { return {static_cast<const char*>(data_), size_}; }

 private:
  void* data_;
  std::size_t size_;
};

std::string ErrnoMessage(int err) { return std::generic_category().message(err); }

}  // namespace

std::string_view NgsimColumnName(NgsimColumn c) {
  const int i = static_cast<int>(c);
  MPDM_CHECK_ARGUMENT(i >= 0 && i < kNgsimColumnCount, "c", "not an NGSIM column");
  return kColumnNames[i];
}

NgsimTable ParseNgsim(std::string_view text, std::string_view source,
                      const NgsimReadOptions& options) {
  return Parser(text, source, options).Run();
}

NgsimTable ReadNgsimFile(const std::string& path, const NgsimReadOptions& options) {
  int fd;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) throw FileError(path, 0, "cannot open: " + ErrnoMessage(errno));
  FileDescriptor file(fd);

  struct stat st {};
  if (::fstat(fd, &st) != 0) throw FileError(path, 0, "cannot open: " + ErrnoMessage(errno));
  if (S_ISDIR(st.st_mode)) throw FileError(path, 0, "cannot open: " + ErrnoMessage(EISDIR));
  if (S_ISREG(st.st_mode) && IsGzipFile(path))
    return ParseNgsim(ReadWholeFile(path), path, options);

  if (S_ISREG(st.st_mode) && st.st_size > 0) {
    const auto size = static_cast<std::size_t>(st.st_size);
    int flags = MAP_PRIVATE;
#ifdef MAP_POPULATE
    flags |= MAP_POPULATE;  // one bulk fault-in instead of one fault per few pages
#endif
    void* data = ::mmap(nullptr, size, PROT_READ, flags, fd, 0);
    if (data != MAP_FAILED) {
      Mapping mapping(data, size);
      ::madvise(data, size, MADV_SEQUENTIAL);
      return ParseNgsim(mapping.view(), path, options);
    }
  }

  // Pipes, character devices, files the kernel reports as empty (/proc) or mmap refused.
  std::string buffer;
  if (S_ISREG(st.st_mode) && st.st_size > 0) buffer.reserve(static_cast<std::size_t>(st.st_size));
  char chunk[1 << 16];
  for (;;) {
    const ssize_t got = ::read(fd, chunk, sizeof chunk);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw FileError(path, 0, "cannot read: " + ErrnoMessage(errno));
    }
    if (got == 0) break;
    buffer.append(chunk, static_cast<std::size_t>(got));
  }
  return ParseNgsim(buffer, path, options);
}

}  // namespace mpdm
