#include "progress.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

namespace mpdm::cli {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kTtyRedrawInterval = 0.1;  // seconds: at most ~10 redraws a second
constexpr int kBarWidth = 20;
constexpr double kMinElapsedForRate = 0.01;  // seconds; below this a rate is noise
constexpr int kDefaultColumns = 80;

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

// 4500 -> "4500", 12.5 -> "12.5".
std::string FormatCount(double value) {
  if (std::fabs(value) < 1e15 && value == std::floor(value)) return Format("%.0f", value);
  return Format("%.1f", value);
}

std::string FormatRate(double rate) {
  if (rate >= 100) return Format("%.0f", rate);
  if (rate >= 10) return Format("%.1f", rate);
  return Format("%.2f", rate);
}

// 4.2 -> "0:04", 3725 -> "1:02:05".
std::string ClockTime(double seconds) {
  const long total = std::lround(std::max(0.0, seconds));
  const long h = total / 3600;
  const long m = (total / 60) % 60;
  const long s = total % 60;
  char buffer[48];
  if (h > 0) {
    std::snprintf(buffer, sizeof(buffer), "%ld:%02ld:%02ld", h, m, s);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%ld:%02ld", m, s);
  }
  return buffer;
}

// 4.2 -> "4s" ("4.2s" when precise), 125 -> "2m05s", 3725 -> "1h02m".
std::string ShortDuration(double seconds, bool precise) {
  seconds = std::max(0.0, seconds);
  if (seconds < 60) return Format(precise ? "%.1fs" : "%.0fs", seconds);
  const long total = std::lround(seconds);
  char buffer[48];
  if (total < 3600) {
    std::snprintf(buffer, sizeof(buffer), "%ldm%02lds", total / 60, total % 60);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%ldh%02ldm", total / 3600, (total / 60) % 60);
  }
  return buffer;
}

int TerminalColumns(std::FILE* out) {
  winsize size{};
  if (ioctl(fileno(out), TIOCGWINSZ, &size) == 0 && size.ws_col > 0) return size.ws_col;
  return kDefaultColumns;
}

}  // namespace

struct Progress::Impl {
  std::string label;
  double total = 0;
  std::string unit;
  std::FILE* out = nullptr;
  double plain_interval_s = 5.0;
  bool tty = false;

  Clock::time_point start = Clock::now();
  Clock::time_point last_output = start;
  bool drawn = false;  // TTY: a line is on screen
  std::size_t drawn_length = 0;
  bool finished = false;

  double done = 0;
  std::string note;

  bool KnownTotal() const { return total > 0; }

  double Elapsed(Clock::time_point now) const {
    return std::chrono::duration<double>(now - start).count();
  }

  // Items per second, or a negative value when it would be meaningless.
  double Rate(double elapsed) const {
    if (elapsed < kMinElapsedForRate || done <= 0) return -1;
    return done / elapsed;
  }

  int Percent() const {
    const double fraction = std::clamp(done / total, 0.0, 1.0);
    return static_cast<int>(std::floor(fraction * 100.0));
  }

  // `label [#####.....] 45% 4500/10000 items 1234 items/s ETA 0:04 note`
  std::string TtyLine(double elapsed, bool final) const {
    std::string line = label;
    const double rate = Rate(elapsed);
    if (KnownTotal()) {
      const int filled =
          static_cast<int>(std::floor(std::clamp(done / total, 0.0, 1.0) * kBarWidth));
      line += " [" + std::string(static_cast<std::size_t>(filled), '#') +
              std::string(static_cast<std::size_t>(kBarWidth - filled), '.') + "] " +
              std::to_string(Percent()) + "% " + FormatCount(done) + "/" + FormatCount(total);
    } else {
      line += " " + FormatCount(done);
    }
    line += " " + unit;
    if (rate >= 0) line += " " + FormatRate(rate) + " " + unit + "/s";
    if (final) {
      line += " in " + ClockTime(elapsed);
    } else if (KnownTotal() && rate > 0 && done < total) {
      line += " ETA " + ClockTime((total - done) / rate);
    }
    if (!note.empty()) line += " " + note;
    return line;
  }

  // `label: 4500/10000 items (45%), 1234 items/s, ETA 4s, note`
  std::string PlainLine(double elapsed, bool final) const {
    std::string line = label + ": " + FormatCount(done);
    if (KnownTotal()) line += "/" + FormatCount(total);
    line += " " + unit;
    if (KnownTotal()) line += " (" + std::to_string(Percent()) + "%)";
    const double rate = Rate(elapsed);
    if (rate >= 0) line += ", " + FormatRate(rate) + " " + unit + "/s";
    if (final) {
      line += ", done in " + ShortDuration(elapsed, /*precise=*/true);
    } else if (KnownTotal() && rate > 0 && done < total) {
      line += ", ETA " + ShortDuration((total - done) / rate, /*precise=*/false);
    }
    if (!note.empty()) line += ", " + note;
    return line;
  }

  void Draw(Clock::time_point now, bool final) {
    if (out == nullptr) return;
    const double elapsed = Elapsed(now);
    if (tty) {
      std::string line = TtyLine(elapsed, final);
      // Stay within one terminal row so that '\r' returns to the line's start.
      const auto columns = static_cast<std::size_t>(std::max(1, TerminalColumns(out) - 1));
      if (line.size() > columns) line.resize(columns);
      std::string text = "\r" + line;
      if (drawn_length > line.size()) text += std::string(drawn_length - line.size(), ' ');
      if (final) text += '\n';
      std::fputs(text.c_str(), out);
      drawn = !final;
      drawn_length = final ? 0 : line.size();
    } else {
      std::fputs((PlainLine(elapsed, final) + "\n").c_str(), out);
    }
    std::fflush(out);
    last_output = now;
  }
};

Progress::Progress(std::string label, double total, std::string unit, std::FILE* out,
                   double plain_interval_s)
    : impl_(new Impl) {
  impl_->label = std::move(label);
  impl_->total = std::isfinite(total) ? total : 0;
  impl_->unit = std::move(unit);
  impl_->out = out;
  impl_->plain_interval_s = plain_interval_s;
  impl_->tty = out != nullptr && isatty(fileno(out)) != 0;
}

Progress::~Progress() {
  try {
    Finish();
  } catch (...) {  // a destructor must not throw
  }
  delete impl_;
}

void Progress::Update(double done, const std::string& note) {
  if (impl_->finished) return;
  if (std::isfinite(done)) impl_->done = done;
  impl_->note = note;
  const Clock::time_point now = Clock::now();
  const double since_output = std::chrono::duration<double>(now - impl_->last_output).count();
  if (impl_->tty) {
    if (!impl_->drawn || since_output >= kTtyRedrawInterval) impl_->Draw(now, false);
  } else if (since_output >= impl_->plain_interval_s) {
    impl_->Draw(now, false);
  }
}

void Progress::Finish(const std::string& note) {
  if (impl_->finished) return;
  impl_->finished = true;
  if (!note.empty()) impl_->note = note;
  impl_->Draw(Clock::now(), true);
}

}  // namespace mpdm::cli
