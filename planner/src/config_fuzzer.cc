// libFuzzer target for the planner configuration JSON (`--config FILE.json`): any text must be
// refused (not JSON; InputError naming the key; std::invalid_argument from Validate naming the
// field) or give a valid configuration that writes back and reads again to the same one.
// Anything else (another exception, a crash, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/planner/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  mpdm::PlannerConfig config;
  try {
    config = mpdm::PlannerConfigFromJson(j);
    mpdm::Validate(config);
  } catch (const mpdm::InputError&) {
    return 0;
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const nlohmann::json out = mpdm::ToJson(config);
  if (mpdm::ToJson(mpdm::PlannerConfigFromJson(out)) != out) std::abort();
  return 0;
}
