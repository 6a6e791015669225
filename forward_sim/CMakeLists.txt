# forward_sim: closed-loop multi-agent stepping on lanes, collision and safety queries.
mpdm_add_library(forward_sim
  SOURCES src/vehicle.cc src/world.cc src/collision.cc src/simulator.cc
          src/recorded_state.cc
  DEPS mpdm::common)

mpdm_add_test(forward_sim_test
  SOURCES src/vehicle_test.cc src/world_test.cc src/collision_test.cc src/simulator_test.cc
          src/recorded_state_test.cc
  DEPS mpdm::forward_sim)
