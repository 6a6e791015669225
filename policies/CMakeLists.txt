# policies: closed-loop drivers (IDM, pure pursuit, lane change paths with OMPL, MOBIL).
mpdm_add_library(policies
  SOURCES src/idm.cc src/mobil.cc src/pure_pursuit.cc src/lane_change_path.cc
          src/lane_policies.cc
  DEPS mpdm::forward_sim
  PRIVATE_DEPS ompl::ompl)

mpdm_add_test(policies_test
  SOURCES src/idm_test.cc src/mobil_test.cc src/pure_pursuit_test.cc
          src/lane_change_path_test.cc src/lane_policies_test.cc
  DEPS mpdm::policies)

# Vehicle-steps per second of closed-loop rollouts (forward_sim stepping policies' drivers).
mpdm_add_benchmark(rollout_benchmark SOURCES src/rollout_benchmark.cc DEPS mpdm::policies)
