#pragma once
// The evaluation figures of behaviour models (issue #5) as PNGs, composed from the protocol's
// metrics (mpdm/prediction/metrics.h: TTLC bins, prediction distribution, reliability bins and
// ECE come from ComputeMetrics, never recomputed here).
//
// Each function creates `dir` when missing and returns the paths it wrote. Errors: mpdm::InputError
// when there is nothing to plot (no rows; no lane-change samples for the TTLC figures),
// mpdm::FileError naming the directory or file that cannot be created or written.

#include <string>
#include <utility>
#include <vector>

#include "mpdm/prediction/metrics.h"
#include "mpdm/viz/plot.h"

namespace mpdm::cli {

// DIR/nll_vs_ttlc.png: NLL of LC-event samples per 0.5 s TTLC bin over 0..8 s, with the NLL of
// LK-event samples as a reference line.
// DIR/prediction_distribution.png: for LCL events and LCR events (two panels), the fraction of
// samples predicted LK / LCL / LCR per TTLC bin as stacked bars (the paper's Fig. 7, right).
// DIR/reliability.png: reliability diagram of the arg-max confidence, ECE in the title.
// `model_label` names the model in the titles (e.g. "VBIN").
std::vector<std::string> WriteBehaviorPlots(const std::vector<PredictionRow>& rows,
                                            const std::string& model_label, const std::string& dir);

// For `mpdm eval --compare`: DIR/compare_nll_vs_ttlc.png, the NLL-vs-TTLC lines of all models in
// one panel; DIR/compare_lcr_distribution.png, the first model's LCR-event prediction
// distribution as stacked bars with each other model's fraction predicted LCR as a line.
// Precondition (std::invalid_argument): at least one model.
std::vector<std::string> WriteComparisonPlots(
    const std::vector<std::pair<std::string, std::vector<PredictionRow>>>& models,
    const std::string& dir);
// The same from each model's ComputeMetrics (for callers that keep metrics, not rows).
std::vector<std::string> WriteComparisonPlots(
    const std::vector<std::pair<std::string, BehaviorMetrics>>& models, const std::string& dir);

// The figures themselves, for callers composing their own pages. `models` as above.
viz::Figure NllByTtlcFigure(const std::vector<std::pair<std::string, BehaviorMetrics>>& models);
viz::Figure PredictionDistributionFigure(const BehaviorMetrics& m, const std::string& model_label);
viz::Figure ReliabilityFigure(const BehaviorMetrics& m, const std::string& model_label);

}  // namespace mpdm::cli
