// libFuzzer target for model files (safetensors): any bytes must be refused with a FileError
// naming the file, or parse; a parsed file serializes and parses again to the same bytes, and a
// file that names a behaviour network either builds it with its parameters or is refused (an
// unknown kind, a config out of range, a tensor missing or misshapen). Anything else (another
// exception, a crash, an allocation beyond libFuzzer's limit, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "mpdm/common/error.h"
#include "mpdm/prediction/models.h"
#include "mpdm/prediction/safetensors.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  mpdm::Safetensors file;
  try {
    file = mpdm::ParseSafetensors(bytes, "fuzz.safetensors");
  } catch (const mpdm::InputError&) {
    return 0;
  }
  const std::string written = mpdm::SerializeSafetensors(file);
  if (mpdm::SerializeSafetensors(mpdm::ParseSafetensors(written, "fuzz-roundtrip")) != written) {
    std::abort();
  }
  try {
    mpdm::BehaviorNetFromSafetensors(file, "fuzz.safetensors");
  } catch (const mpdm::InputError&) {
  }
  return 0;
}
