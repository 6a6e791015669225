#pragma once
// The protocol's metrics (../shared/docs/behavior-evaluation.md, "Metrics"), computed from a
// table of per-sample predictions so that any model, and predictions read back from CSV, are
// scored by the same code. Prediction = class of highest likelihood.

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "mpdm/prediction/batch.h"

namespace mpdm {

struct PredictionRow {
  std::string recording;
  std::int64_t vehicle_id = 0;
  std::int32_t frame = 0;
  std::uint32_t event_id = 0;
  bool lane_change_event = false;  // event_type LC (else LK)
  double ttlc = std::numeric_limits<double>::infinity();
  Behavior label = Behavior::kLaneKeep;
  std::array<double, kBehaviors> p{};  // P(LK), P(LCL), P(LCR)

  Behavior predicted() const;
};

struct ClassScores {
  long tp = 0, fp = 0, critical_fn = 0, critical_fp = 0;
  double precision = 0, recall = 0, f1 = 0;
};

inline constexpr int kTtlcBins = 16;  // 0.5 s bins over 0..8 s

struct BehaviorMetrics {
  long samples = 0, lc_events = 0, lk_events = 0;
  ClassScores micro;                      // over LCL and LCR: the headline
  std::array<ClassScores, 2> per_class;   // [0] LCL, [1] LCR
  long critical_fn = 0, critical_fp = 0;  // as the paper's Table IV
  double nll = 0;
  std::array<double, kTtlcBins> nll_by_ttlc{};  // LC-event samples per 0.5 s bin (NaN: empty)
  std::array<long, kTtlcBins> count_by_ttlc{};
  double nll_lk_events = 0;
  double average_prediction_time = 0;  // s, over LC events
  // Fraction of LCL-event (index 0) and LCR-event (index 1) samples predicted LK/LCL/LCR per TTLC
  // bin (the paper's Fig. 7, right).
  std::array<std::array<std::array<double, kBehaviors>, kTtlcBins>, 2> distribution{};
  // Calibration: expected calibration error over 10 confidence bins and the diagram's bins.
  double ece = 0;
  struct ReliabilityBin {
    double confidence = 0, accuracy = 0;
    long count = 0;
  };
  std::array<ReliabilityBin, 10> reliability{};
};

// Precondition (std::invalid_argument otherwise): probabilities finite and non-negative.
BehaviorMetrics ComputeMetrics(const std::vector<PredictionRow>& rows);

// One LC event's prediction time from its samples' predictions (the protocol's walk): `hits[k]`
// is whether the sample with TTLC = ttlc[k] (ascending, all <= 4 s) was predicted with its own
// label. Walks from the smallest TTLC; more than three consecutive misses end the walk; returns
// the TTLC of the earliest hit reached (0 when none).
double PredictionTime(const std::vector<double>& ttlc, const std::vector<bool>& hits);

// The temperature T > 0 that minimises the NLL of softmax(log p / T) over the rows (golden-
// section search on log T in [1/8, 8]); 1 for an empty table.
double FitTemperature(const std::vector<PredictionRow>& rows);
// The rows' probabilities rescaled by temperature T.
void ApplyTemperature(std::vector<PredictionRow>& rows, double temperature);

// CSV with exactly the columns
// recording,vehicle_id,frame,event_id,event_type,ttlc_s,label,p_lk,p_lcl,p_lcr.
void WritePredictionsCsv(const std::vector<PredictionRow>& rows, const std::string& path);
std::vector<PredictionRow> ReadPredictionsCsv(const std::string& path);

}  // namespace mpdm
