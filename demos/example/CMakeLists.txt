# A program outside the repository's build that uses the installed package, as any project would:
#   cmake --install build --prefix /tmp/mpdm-install
#   cmake -S demos/example -B /tmp/mpdm-example -DCMAKE_PREFIX_PATH=/tmp/mpdm-install
#   cmake --build /tmp/mpdm-example && /tmp/mpdm-example/mpdm_example
cmake_minimum_required(VERSION 3.25)
project(mpdm_example LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(vbin_mpdm 0.1 REQUIRED)

add_executable(mpdm_example main.cc)
target_link_libraries(mpdm_example PRIVATE mpdm::planner)
