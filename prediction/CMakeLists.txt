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
    src/safetensors.cc
    src/metrics.cc
    src/training.cc
  DEPS mpdm::common Eigen3::Eigen nlohmann_json::nlohmann_json)

mpdm_add_test(prediction_nn_test
  SOURCES src/nn_test.cc src/models_test.cc src/safetensors_test.cc
  DEPS mpdm::prediction)
mpdm_add_test(prediction_dataset_test
  SOURCES src/features_test.cc src/dataset_test.cc src/metrics_test.cc
  DEPS mpdm::prediction)

mpdm_add_benchmark(inference_benchmark SOURCES src/inference_benchmark.cc DEPS mpdm::prediction)

# Dataset build of a generated 15-minute recording (needs the traffic generator).
mpdm_add_benchmark(dataset_benchmark SOURCES src/dataset_benchmark.cc DEPS mpdm::prediction mpdm::traffic)
