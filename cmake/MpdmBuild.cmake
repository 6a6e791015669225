# Shared build settings and helpers for every module.
include(GNUInstallDirs)

add_library(mpdm_warnings INTERFACE)
target_compile_options(mpdm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual)
if(MPDM_WERROR)
  target_compile_options(mpdm_warnings INTERFACE -Werror)
endif()

# Instruction set for every target (one setting for all: Eigen's alignment must agree between
# files). The widest level the build machine runs, so the binaries run where they are built:
# x86-64-v4 (AVX-512) makes VBIN's inference 1.7x faster than x86-64-v3 (AVX2 + FMA), which
# halves it against SSE2 (docs/speed.md). -DMPDM_ARCH=x86-64-v3 for machines without AVX-512,
# -DMPDM_ARCH= (empty) for portable SSE2 builds.
if(NOT DEFINED MPDM_ARCH AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  include(CheckCXXSourceRuns)
  # x86-64-v4's AVX-512 subsets, one by one: clang 14 does not know the level's name.
  check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx512f\") && __builtin_cpu_supports(\"avx512bw\") && __builtin_cpu_supports(\"avx512cd\") && __builtin_cpu_supports(\"avx512dq\") && __builtin_cpu_supports(\"avx512vl\") ? 0 : 1; }"
                        MPDM_HOST_HAS_X86_64_V4)
  check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1; }"
                        MPDM_HOST_HAS_AVX2)
  if(MPDM_HOST_HAS_X86_64_V4)
    set(MPDM_ARCH "x86-64-v4" CACHE STRING "-march for all targets (empty: compiler default)")
  elseif(MPDM_HOST_HAS_AVX2)
    set(MPDM_ARCH "x86-64-v3" CACHE STRING "-march for all targets (empty: compiler default)")
  else()
    set(MPDM_ARCH "" CACHE STRING "-march for all targets (empty: compiler default)")
  endif()
endif()
if(MPDM_ARCH)
  add_compile_options(-march=${MPDM_ARCH})
endif()
# GCC 12's own AVX-512 intrinsics (_mm256_undefined_pd inside _mm512_extractf64x4_pd, which
# Eigen's reductions call) trip -Wuninitialized in every file that uses Eigen: GCC bug 105593,
# fixed in GCC 13. Only there are the two warnings off; clang and other levels keep them.
if(MPDM_ARCH STREQUAL "x86-64-v4" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU"
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(mpdm_warnings INTERFACE -Wno-uninitialized -Wno-maybe-uninitialized)
endif()

if(MPDM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# mpdm_add_library(NAME SOURCES... DEPS...)
#   One module = one library `mpdm_<name>` (alias mpdm::<name>) whose public headers live in
#   <module>/include/mpdm/<name>/.
function(mpdm_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(mpdm_${name} ${ARG_SOURCES})
  add_library(mpdm::${name} ALIAS mpdm_${name})
  target_include_directories(mpdm_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
  # The warning flags are ours: $<BUILD_INTERFACE> keeps them out of the installed link interface
  # (a static library's private dependencies are exported as $<LINK_ONLY:...>).
  target_link_libraries(mpdm_${name} PUBLIC ${ARG_DEPS}
                        PRIVATE $<BUILD_INTERFACE:mpdm_warnings> ${ARG_PRIVATE_DEPS})
  # Installed as the package vbin_mpdm (top-level CMakeLists.txt): the library as mpdm::<name>
  # and its public headers.
  set_target_properties(mpdm_${name} PROPERTIES EXPORT_NAME ${name})
  if(MPDM_BUILD_FUZZERS)
    # Coverage feedback and sanitizers inside the library the fuzzers drive, not only in them.
    target_compile_options(mpdm_${name} PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  endif()
  install(TARGETS mpdm_${name} EXPORT vbin_mpdmTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/include)
    install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  endif()
endfunction()

# mpdm_add_test(NAME SOURCES... DEPS... [LABELS ...] [RESOURCE_LOCK NAME])
#   A GoogleTest executable registered with ctest. Tests that read ../shared/data get
#   MPDM_DATA_DIR in their environment. Tests that share a RESOURCE_LOCK never run at the same
#   time under ctest -j (the DDS tests: a domain id derived from the pid can collide).
function(mpdm_add_test name)
  cmake_parse_arguments(ARG "" "RESOURCE_LOCK" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main mpdm_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  set(lock "")
  if(ARG_RESOURCE_LOCK)
    set(lock RESOURCE_LOCK ${ARG_RESOURCE_LOCK})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "MPDM_DATA_DIR=${MPDM_DATA_DIR}" LABELS "${ARG_LABELS}" ${lock})
endfunction()

# mpdm_add_fuzzer(NAME SOURCES... DEPS...)
#   A libFuzzer target (bin/NAME) with ASan and UBSan, built only with -DMPDM_BUILD_FUZZERS=ON
#   (clang); scripts/fuzz.sh runs every one of them for a bounded time.
function(mpdm_add_fuzzer name)
  if(NOT MPDM_BUILD_FUZZERS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} mpdm_warnings)
  set_property(GLOBAL APPEND PROPERTY MPDM_FUZZERS ${name})
endfunction()

# mpdm_add_benchmark(NAME SOURCES... DEPS...)
function(mpdm_add_benchmark name)
  if(NOT MPDM_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark mpdm_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()

include(GoogleTest)

# mpdm_collect_links(TARGET OUT)
#   Every target TARGET links, directly or through others (aliases resolved, generator
#   expressions such as $<LINK_ONLY:...> unwrapped).
function(mpdm_collect_links target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(NOT TARGET ${t})
      continue()
    endif()
    get_target_property(real ${t} ALIASED_TARGET)
    if(real)
      set(t ${real})
    endif()
    if(t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(deps ${t} LINK_LIBRARIES)
    get_target_property(ideps ${t} INTERFACE_LINK_LIBRARIES)
    foreach(d IN LISTS deps ideps)
      string(REGEX REPLACE "^\\$<[A-Z_]+:(.*)>$" "\\1" d "${d}")
      if(d AND NOT d MATCHES "-NOTFOUND$")
        list(APPEND todo ${d})
      endif()
    endforeach()
  endwhile()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()

# mpdm_forbid_links(TARGET FORBIDDEN...)
#   Fails the configuration when TARGET links one of FORBIDDEN: a library that must be
#   deployable without them (the planner service without the simulator).
function(mpdm_forbid_links target)
  if(NOT TARGET ${target})
    return()
  endif()
  mpdm_collect_links(${target} links)
  foreach(f IN LISTS ARGN)
    if(f IN_LIST links)
      message(FATAL_ERROR "${target} links ${f}, which it must not (docs/dds.md)")
    endif()
  endforeach()
endfunction()
