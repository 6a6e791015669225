# prediction: behaviour dataset (features, samples, batches), the behaviour networks (VBIN and its
# baselines, Eigen only), model files, training and evaluation.
mpdm_add_library(prediction
  SOURCES
    src/features.cc
    src/dataset.cc
    src/nn.cc
    src/models.cc
    src/vbin.cc
    src/vlstm.cc
    src/slstm.cc
    src/clstm.cc
    src/simp.cc
    src/social_pooling.cc
    src/safetensors.cc
    src/metrics.cc
    src/training.cc
    src/scene_batch.cc
    src/behavior_predictor.cc
  DEPS mpdm::common Eigen3::Eigen nlohmann_json::nlohmann_json)
# The networks are Eigen expression templates: at -O3 GCC vectorises and inlines the gate loops
# and the products' packing that -O2 (RelWithDebInfo, the default build) leaves scalar or out of
# line, and the forward pass gets 10-20 % faster (docs/speed.md). Only the network files: at -O3
# GCC 12 raises false -Wrestrict errors on string concatenation elsewhere (GCC bug 105651).
# Debug builds keep their -O0.
set_source_files_properties(src/nn.cc src/vbin.cc src/vlstm.cc src/slstm.cc src/clstm.cc
                            src/simp.cc
                            PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:RelWithDebInfo>:-O3>")

mpdm_add_test(prediction_nn_test
  SOURCES src/nn_test.cc src/models_test.cc src/safetensors_test.cc
  DEPS mpdm::prediction)
mpdm_add_test(prediction_dataset_test
  SOURCES src/features_test.cc src/dataset_test.cc src/metrics_test.cc
  DEPS mpdm::prediction)

# The bundled models (models/*.safetensors), for the tests and benchmarks that serve them.
set(MPDM_MODELS_DIR "${PROJECT_SOURCE_DIR}/models")

# The planner's predictor and training on generated traffic (needs the traffic generator).
mpdm_add_test(prediction_predictor_test
  SOURCES src/behavior_predictor_test.cc src/training_test.cc
  DEPS mpdm::prediction mpdm::traffic)
target_compile_definitions(prediction_predictor_test PRIVATE MPDM_MODELS_DIR="${MPDM_MODELS_DIR}")

mpdm_add_benchmark(inference_benchmark SOURCES src/inference_benchmark.cc DEPS mpdm::prediction)
if(TARGET inference_benchmark)
  target_compile_definitions(inference_benchmark PRIVATE MPDM_MODELS_DIR="${MPDM_MODELS_DIR}")
endif()

# Training throughput of VBIN and VLSTM on a small generated dataset.
mpdm_add_benchmark(training_benchmark SOURCES src/training_benchmark.cc DEPS mpdm::prediction mpdm::traffic)

# Dataset build of a generated 15-minute recording (needs the traffic generator).
mpdm_add_benchmark(dataset_benchmark SOURCES src/dataset_benchmark.cc DEPS mpdm::prediction mpdm::traffic)

# The libtorch peer (src/torch_peer/): VBIN and VLSTM in libtorch with the bundled weights, its
# equivalence test and the side-by-side speed benchmark. Only when Debian's libtorch-dev is
# installed (-DMPDM_TORCH_PEER=OFF to skip it even then); nothing else links libtorch.
option(MPDM_TORCH_PEER "Build the libtorch peer benchmark and test when libtorch is found" ON)
if(MPDM_TORCH_PEER)
  find_package(Torch QUIET CONFIG)
endif()
if(MPDM_TORCH_PEER AND Torch_FOUND)
  message(STATUS "libtorch ${Torch_VERSION}: building the libtorch peer benchmark and test")
  add_library(mpdm_torch_peer STATIC src/torch_peer/torch_behavior_net.cc)
  target_include_directories(mpdm_torch_peer PUBLIC src src/torch_peer)
  target_link_libraries(mpdm_torch_peer PUBLIC mpdm::prediction torch PRIVATE mpdm_warnings)
  mpdm_add_test(prediction_torch_peer_test
    SOURCES src/torch_peer/torch_behavior_net_test.cc DEPS mpdm_torch_peer)
  target_compile_definitions(prediction_torch_peer_test PRIVATE MPDM_MODELS_DIR="${MPDM_MODELS_DIR}")
  mpdm_add_benchmark(torch_peer_benchmark
    SOURCES src/torch_peer/torch_peer_benchmark.cc DEPS mpdm_torch_peer)
  if(TARGET torch_peer_benchmark)
    target_compile_definitions(torch_peer_benchmark PRIVATE MPDM_MODELS_DIR="${MPDM_MODELS_DIR}")
  endif()
else()
  if(MPDM_TORCH_PEER)
    set(why "libtorch-dev is not installed")
  else()
    set(why "MPDM_TORCH_PEER is OFF")
  endif()
  message(STATUS "${why}: the libtorch peer benchmark and test are skipped")
  # Listed, and reported as skipped, so that a run without the peer says what it left out.
  add_test(NAME prediction_torch_peer_test
           COMMAND ${CMAKE_COMMAND} -E echo "SKIPPED: ${why}")
  set_tests_properties(prediction_torch_peer_test PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
endif()

# Hostile model files: the safetensors reader and the network built from one (scripts/fuzz.sh).
mpdm_add_fuzzer(safetensors_fuzzer SOURCES src/safetensors_fuzzer.cc DEPS mpdm::prediction)
