#pragma once
// Progress reporting for long work. On a terminal: one line redrawn in place (a bar, the counts,
// a rate and an ETA). Otherwise (logs, CI): a plain line at most every `plain_interval_s`.

#include <cstdio>
#include <string>

namespace mpdm::cli {

class Progress {
 public:
  // total <= 0: unknown total (no bar, no ETA).
  Progress(std::string label, double total, std::string unit = "items", std::FILE* out = stderr,
           double plain_interval_s = 5.0);
  ~Progress();  // finishes the line
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Sets the absolute count done and an optional free text (e.g. "loss 0.41").
  void Update(double done, const std::string& note = "");
  void Finish(const std::string& note = "");

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace mpdm::cli
