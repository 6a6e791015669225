#include "mpdm/calibration/data_sources.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string_view>

#include <nlohmann/json.hpp>

#include "csv_fields.h"
#include "mpdm/common/error.h"

namespace mpdm {
namespace {

using calibration_internal::SplitFields;
using calibration_internal::Trim;

std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, "cannot open");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

CalibrationSources LoadCalibrationSources(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path, 0, "cannot open the calibration sources file");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  // `prefix` names the enclosing object in messages ("highd.").
  const auto text = [&](const nlohmann::json& o, const std::string& key,
                        const std::string& prefix = "") {
    if (!o.contains(key) || !o.at(key).is_string() || o.at(key).get<std::string>().empty()) {
      throw FileError(path, 0, "'" + prefix + key + "' must be a non-empty string");
    }
    return o.at(key).get<std::string>();
  };
  const auto files = [&](const nlohmann::json& o, const std::string& key,
                         const std::string& prefix = "") {
    if (!o.contains(key) || !o.at(key).is_array() || o.at(key).empty()) {
      throw FileError(path, 0, "'" + prefix + key + "' must be a non-empty list of files");
    }
    std::vector<std::string> out;
    for (const nlohmann::json& f : o.at(key)) {
      if (!f.is_string() || f.get<std::string>().empty()) {
        throw FileError(path, 0, "'" + prefix + key + "' holds an entry that is not a file");
      }
      out.push_back(f.get<std::string>());
    }
    return out;
  };
  if (!j.is_object()) throw FileError(path, 0, "expected a JSON object");
  CalibrationSources s;
  s.description = text(j, "description");
  s.car_following_dtw = files(j, "car_following_dtw");
  s.us101_tracks = files(j, "us101_tracks");
  s.gap_features = text(j, "gap_features");
  s.raw_positions = text(j, "raw_positions");
  // The highD part is optional: a sources file without it calibrates NGSIM only.
  if (j.contains("highd")) {
    const nlohmann::json& h = j.at("highd");
    if (!h.is_object()) throw FileError(path, 0, "'highd' must be an object");
    s.highd.description = text(h, "description", "highd.");
    s.highd.fit = files(h, "fit", "highd.");
    s.highd.validation = files(h, "validation", "highd.");
  }
  return s;
}

std::string DefaultCalibrationSourcesFile() { return MPDM_CALIBRATION_SOURCES_FILE; }

GapFeatures ReadGapFeatures(const std::string& path) {
  const std::string text = ReadWholeFile(path);
  GapFeatures out;
  std::size_t pos = 0, line_no = 0;
  int lead_col = -1, lag_col = -1;
  std::size_t columns = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view line = Trim(
        std::string_view(text).substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
    pos = nl == std::string::npos ? text.size() : nl + 1;
    ++line_no;
    if (line.empty()) continue;
    const std::vector<std::string_view> f = SplitFields(line);
    if (lead_col < 0) {
      for (std::size_t i = 0; i < f.size(); ++i) {
        if (f[i] == "ego_to_target_lane_preceding_s_distance_m") lead_col = static_cast<int>(i);
        if (f[i] == "ego_to_target_lane_following_s_distance_m") lag_col = static_cast<int>(i);
      }
      if (lead_col < 0 || lag_col < 0) {
        throw FileError(path, line_no,
                        "header lacks ego_to_target_lane_preceding_s_distance_m or "
                        "ego_to_target_lane_following_s_distance_m");
      }
      columns = f.size();
      continue;
    }
    if (f.size() != columns) {
      throw FileError(
          path, line_no,
          "expected " + std::to_string(columns) + " fields, found " + std::to_string(f.size()));
    }
    for (int col : {lead_col, lag_col}) {
      const std::string_view s = f[static_cast<std::size_t>(col)];
      double v = 0;
      const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) {
        throw FileError(path, line_no, "'" + std::string(s) + "' is not a number");
      }
      (col == lead_col ? out.lead_m : out.lag_m).push_back(v);
    }
  }
  if (lead_col < 0) throw FileError(path, 0, "empty file");
  return out;
}

}  // namespace mpdm
