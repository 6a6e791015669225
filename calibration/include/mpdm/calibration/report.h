#pragma once
// The calibration's report: the text of docs/calibration.md, from a calibration and its
// validation.

#include <string>

#include "mpdm/calibration/calibration.h"
#include "mpdm/calibration/highd_calibration.h"
#include "mpdm/calibration/validation.h"

namespace mpdm {

// Data sources, tables of fitted values with their errors and counts, the resulting population,
// and the validation section when `validation` is given.
std::string CalibrationMarkdown(const CalibrationResult& result,
                                const ValidationResult* validation);

// The text of docs/calibration-highd.md: the recordings read, every highD fit with its data,
// method and error, the resulting population, and, when given, the validation against the
// held-out recordings: generated traffic with the fitted population (`calibrated`) side by side
// with the same scenario driven by today's population (`baseline`, may be null). A non-empty
// `figure` (a path relative to the doc) is embedded below the validation table.
std::string HighDCalibrationMarkdown(const HighDCalibrationResult& result,
                                     const ValidationResult* calibrated,
                                     const ValidationResult* baseline,
                                     const std::string& figure = "");

// The validation section of docs/calibration.md (starts with a "## Validation" heading).
std::string ValidationMarkdown(const ValidationResult& result);

// A markdown table "| bin | a | b |" of the histogram, fractions in percent.
std::string HistogramMarkdown(const Histogram& h, const std::string& unit,
                              const std::string& label_a, const std::string& label_b);

}  // namespace mpdm
