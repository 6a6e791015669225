# closed_loop: closed-loop runs of an ego (MPDM planner or rule-based) in calibrated traffic and
# on recorded traffic (replayed or reactive), scored alike.
mpdm_add_library(closed_loop
  SOURCES src/closed_loop.cc src/recorded_closed_loop.cc src/oracle_predictor.cc
  DEPS mpdm::planner mpdm::traffic nlohmann_json::nlohmann_json)

mpdm_add_test(closed_loop_test
  SOURCES src/closed_loop_test.cc src/recorded_closed_loop_test.cc
  DEPS mpdm::closed_loop)
