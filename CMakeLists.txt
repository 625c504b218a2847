cmake_minimum_required(VERSION 3.25)
project(wmrlab VERSION 0.1.0 LANGUAGES CXX)

# One library target per source folder; the arrows run one way: server -> controllers -> sim.
# Sources are globbed per folder (CONFIGURE_DEPENDS) so that adding a file pair needs no edit here.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(WMRLAB_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(WMRLAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(WMRLAB_BUILD_TESTS "Build the GoogleTest suites" ON)
option(WMRLAB_BUILD_BENCH "Build the benchmark programs in bench/" ON)
option(WMRLAB_WEB_TEST "Register the dashboard's browser test (tests/web); scripts/test turns it on" OFF)
option(WMRLAB_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; see scripts/fuzz)" OFF)
option(WMRLAB_REQUIRE_WEB_TEST "Fail the configure step when the browser test cannot be registered" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS system)

# Warnings every target of ours takes; -Werror only when asked (CI asks).
add_library(wmrlab_warnings INTERFACE)
target_compile_options(wmrlab_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wconversion -Wno-sign-conversion -Wnull-dereference -Wdouble-promotion
  -Wformat=2 -Wimplicit-fallthrough)
if(WMRLAB_WERROR)
  target_compile_options(wmrlab_warnings INTERFACE -Werror)
endif()

add_library(wmrlab_sanitizers INTERFACE)
if(WMRLAB_FUZZ)
  # Every library of a fuzz build is instrumented for coverage (the fuzz targets add the driver).
  target_compile_options(wmrlab_sanitizers INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(wmrlab_sanitizers INTERFACE -fsanitize=address,undefined)
elseif(WMRLAB_SANITIZE)
  target_compile_options(wmrlab_sanitizers INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
  target_link_options(wmrlab_sanitizers INTERFACE -fsanitize=address,undefined)
endif()

function(wmrlab_library name folder)
  # Each top folder's rooms (server/transport, controllers/numerics, ...) join its one library.
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/${folder}/*.cc")
  list(FILTER sources EXCLUDE REGEX "/main\\.cc$")
  add_library(${name} STATIC ${sources})
  target_include_directories(${name} PUBLIC "${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PUBLIC wmrlab_sanitizers PRIVATE wmrlab_warnings)
endfunction()

wmrlab_library(wmrlab_sim sim)
target_link_libraries(wmrlab_sim PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json)

wmrlab_library(wmrlab_controllers controllers)
target_link_libraries(wmrlab_controllers PUBLIC wmrlab_sim NLopt::nlopt Threads::Threads)

wmrlab_library(wmrlab_server server)
target_link_libraries(wmrlab_server PUBLIC wmrlab_controllers SQLite::SQLite3 Boost::system Threads::Threads)
# The git revision goes into a generated header at every build (cmake/write_git_revision.cmake):
# a compile definition would be frozen at configure time and go stale with the next commit.
set(WMRLAB_GIT_REVISION_HEADER "${PROJECT_BINARY_DIR}/generated/wmrlab_git_revision.h")
add_custom_target(wmrlab_git_revision
  COMMAND "${CMAKE_COMMAND}" -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${WMRLAB_GIT_REVISION_HEADER}
          -P "${PROJECT_SOURCE_DIR}/cmake/write_git_revision.cmake"
  BYPRODUCTS "${WMRLAB_GIT_REVISION_HEADER}"
  VERBATIM)
add_dependencies(wmrlab_server wmrlab_git_revision)
# Paths of this checkout and build go into generated headers too, not compile definitions: a
# definition that holds an absolute path changes every command line of every target, so ccache
# could not reuse anything between two clones in different folders (CI clones anew each time).
configure_file(cmake/wmrlab_source_dir.h.in "${PROJECT_BINARY_DIR}/generated/wmrlab_source_dir.h" @ONLY)
target_include_directories(wmrlab_server PUBLIC "${PROJECT_BINARY_DIR}/generated")
target_compile_definitions(wmrlab_server PUBLIC WMRLAB_VERSION="${PROJECT_VERSION}")

set(WMRLAB_HAVE_BINARY OFF)
if(EXISTS "${PROJECT_SOURCE_DIR}/server/cli/main.cc")
  set(WMRLAB_HAVE_BINARY ON)
  add_executable(wmrlab server/cli/main.cc)
  target_link_libraries(wmrlab PRIVATE wmrlab_server wmrlab_warnings)
endif()

if(WMRLAB_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # One test program per source folder; each *_test.cc under tests/<folder>/ joins it.
  # The built binary's path, for the tests that run it as a user would (a header, for ccache).
  if(WMRLAB_HAVE_BINARY)
    file(GENERATE OUTPUT "${PROJECT_BINARY_DIR}/generated/wmrlab_binary_path.h"
         CONTENT "#pragma once\n// Generated by CMakeLists.txt: the wmrlab binary these tests run.\n#define WMRLAB_BINARY \"$<TARGET_FILE:wmrlab>\"\n")
  endif()
  # The stdio fake external controller the external-controller tests start (its modes:
  # tests/controllers/external/fake_controller_law.h), and its path for them (a header, for ccache).
  add_executable(fake_external_controller tests/controllers/external/fake_controller.cc)
  target_include_directories(fake_external_controller PRIVATE "${PROJECT_SOURCE_DIR}")
  target_link_libraries(fake_external_controller PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json wmrlab_warnings)
  file(GENERATE OUTPUT "${PROJECT_BINARY_DIR}/generated/fake_external_controller_path.h"
       CONTENT "#pragma once\n// Generated by CMakeLists.txt: the fake external controller the tests start.\n#define WMRLAB_FAKE_EXTERNAL_CONTROLLER \"$<TARGET_FILE:fake_external_controller>\"\n")
  foreach(folder sim controllers server)
    file(GLOB_RECURSE test_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/tests/${folder}/*_test.cc")
    if(test_sources)
      add_executable(${folder}_tests ${test_sources})
      target_link_libraries(${folder}_tests PRIVATE wmrlab_server GTest::gtest_main GTest::gmock wmrlab_warnings)
      if(WMRLAB_HAVE_BINARY)
        add_dependencies(${folder}_tests wmrlab)
      endif()
      add_dependencies(${folder}_tests fake_external_controller)
      gtest_discover_tests(${folder}_tests WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
                           DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
    endif()
  endforeach()
endif()

if(WMRLAB_BUILD_BENCH)
  file(GLOB bench_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/bench/*.cc")
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
  endif()
  foreach(src ${bench_sources})
    get_filename_component(bench_name "${src}" NAME_WE)
    add_executable(${bench_name} "${src}")
    target_link_libraries(${bench_name} PRIVATE wmrlab_server wmrlab_warnings)
    if(IPOPT_FOUND)
      target_link_libraries(${bench_name} PRIVATE PkgConfig::IPOPT)
      target_compile_definitions(${bench_name} PRIVATE WMRLAB_HAVE_IPOPT=1)
    endif()
  endforeach()
endif()

# The reliability suite (tests/reliability/*_test.py, one CTest test each, sharing
# tests/reliability/harness.py): real `wmrlab serve` processes attacked from the outside on
# loopback. Debian's Python is named by its path: a pyenv python3 first on PATH lacks
# python3-websocket. scripts/setup installs it with curl, sqlite3 and zzuf.
file(GLOB WMRLAB_RELIABILITY_TESTS CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/tests/reliability/*_test.py")
if(WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY AND WMRLAB_RELIABILITY_TESTS)
  set(WMRLAB_SYSTEM_PYTHON /usr/bin/python3)
  if(EXISTS "${WMRLAB_SYSTEM_PYTHON}")
    foreach(reliability_test IN LISTS WMRLAB_RELIABILITY_TESTS)
      get_filename_component(reliability_name "${reliability_test}" NAME_WE)
      string(REGEX REPLACE "_test$" "" reliability_name "${reliability_name}")
      add_test(NAME reliability_${reliability_name} COMMAND "${WMRLAB_SYSTEM_PYTHON}" -u "${reliability_test}"
               WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
      set_tests_properties(reliability_${reliability_name} PROPERTIES TIMEOUT 300 LABELS reliability
        ENVIRONMENT "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>;PYTHONDONTWRITEBYTECODE=1")
    endforeach()
  else()
    message(STATUS "reliability tests not registered: they need /usr/bin/python3 (scripts/setup)")
  endif()
endif()

# The Python client's tests (clients/python/tests/test_client.py, unittest; CTest python_client,
# label python): the package from the source tree (PYTHONPATH, no pip) against a real `wmrlab
# serve` the test starts. Registered when Debian's Python has numpy (scripts/setup installs it).
if(WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY AND EXISTS /usr/bin/python3)
  execute_process(COMMAND /usr/bin/python3 -c "import numpy" RESULT_VARIABLE WMRLAB_PYTHON_NUMPY_MISSING
                  OUTPUT_QUIET ERROR_QUIET)
  if(WMRLAB_PYTHON_NUMPY_MISSING)
    message(STATUS "Python client tests not registered: /usr/bin/python3 has no numpy (scripts/setup)")
  else()
    add_test(NAME python_client COMMAND /usr/bin/python3 -u clients/python/tests/test_client.py
             WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
    set_tests_properties(python_client PROPERTIES TIMEOUT 600 LABELS python
      ENVIRONMENT "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>;PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
  endif()
endif()

# External controllers in Python (issue 15; docs/external-controllers.md): the protocol loop
# without a server (python_controller_protocol, seconds) and the examples against the real
# `wmrlab run --controller-cmd` and `wmrlab serve` over both transports (python_external: the
# Kanayama example equal to the built-in to 1e-12, PID, scipy MPC, misbehaving laws). Same
# conditions as python_client; the MPC test skips without python3-scipy (scripts/setup).
if(WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY AND EXISTS /usr/bin/python3 AND NOT WMRLAB_PYTHON_NUMPY_MISSING)
  foreach(external_test controller_protocol external)
    add_test(NAME python_${external_test} COMMAND /usr/bin/python3 -u clients/python/tests/test_${external_test}.py
             WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
    set_tests_properties(python_${external_test} PROPERTIES TIMEOUT 600 LABELS python
      ENVIRONMENT "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>;PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${PROJECT_SOURCE_DIR}/clients/python")
  endforeach()
endif()

# libFuzzer targets (tests/fuzz/*_fuzz.cc), built only with -DWMRLAB_FUZZ=ON and clang, in a
# build directory of their own (scripts/fuzz makes build-fuzz). They link the project's
# libraries compiled with -fsanitize=fuzzer-no-link,address,undefined.
# deploy/kubernetes checked without a cluster: a schema check, then the pods' scripts run here.
if(WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY AND EXISTS /usr/bin/python3)
  add_test(NAME deploy_kubernetes COMMAND /usr/bin/python3 -u tests/deploy/kubernetes_manifests_test.py
           WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
  set_tests_properties(deploy_kubernetes PROPERTIES TIMEOUT 120 LABELS deploy
    ENVIRONMENT "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>;PYTHONDONTWRITEBYTECODE=1")
endif()

# Studies (issue 16; docs/studies.md): CTest studies_reduced (label studies) runs every
# studies/*.json reduced and fails when a verdict differs from its expected one; the full
# studies are the opt-in target studies_full (reports in reports/<name>/).
if(WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY)
  add_test(NAME studies_reduced COMMAND bash tests/server/cli/run_studies.sh --reduced WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
  set_tests_properties(studies_reduced PROPERTIES TIMEOUT 300 LABELS studies ENVIRONMENT "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>")
endif()
if(WMRLAB_HAVE_BINARY)
  add_custom_target(studies_full COMMAND "${CMAKE_COMMAND}" -E env "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>"
                    bash tests/server/cli/run_studies.sh --full DEPENDS wmrlab
                    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}" USES_TERMINAL
                    COMMENT "every study in full (docs/studies.md gives their run times)")
endif()

# The Slurm tests (tests/slurm, label slurm): a one-node Slurm brought up by
# tests/slurm/slurm-local.sh as a CTest fixture, shared by the tests and stopped after them.
# They need Debian's slurm packages and munge (scripts/setup) and root (slurmd starts the jobs).
find_program(WMRLAB_SLURMCTLD slurmctld PATHS /usr/sbin)
find_program(WMRLAB_MUNGED munged PATHS /usr/sbin)
find_program(WMRLAB_SBATCH sbatch)
if(WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY AND WMRLAB_SLURMCTLD AND WMRLAB_MUNGED AND WMRLAB_SBATCH
   AND EXISTS /usr/bin/python3)
  set(WMRLAB_SLURM_STATE "${PROJECT_BINARY_DIR}/slurm-local")
  add_test(NAME slurm_cluster_start COMMAND bash tests/slurm/slurm-local.sh start "${WMRLAB_SLURM_STATE}"
           WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
  add_test(NAME slurm_cluster_stop COMMAND bash tests/slurm/slurm-local.sh stop "${WMRLAB_SLURM_STATE}"
           WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
  set_tests_properties(slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm_cluster LABELS slurm TIMEOUT 60
                       RESOURCE_LOCK slurm_cluster)
  set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster LABELS slurm TIMEOUT 60
                       RESOURCE_LOCK slurm_cluster)
  foreach(slurm_test sweep shard_failure server_executor)
    if(EXISTS "${PROJECT_SOURCE_DIR}/tests/slurm/${slurm_test}_test.py")
      add_test(NAME slurm_${slurm_test} COMMAND /usr/bin/python3 -u "tests/slurm/${slurm_test}_test.py"
               WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
    else()
      add_test(NAME slurm_${slurm_test} COMMAND bash "tests/slurm/${slurm_test}_test.sh"
               WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
    endif()
    set_tests_properties(slurm_${slurm_test} PROPERTIES FIXTURES_REQUIRED slurm_cluster LABELS slurm TIMEOUT 180
      RESOURCE_LOCK slurm_cluster
      ENVIRONMENT "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>;SLURM_CONF=${WMRLAB_SLURM_STATE}/slurm.conf;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
elseif(WMRLAB_BUILD_TESTS)
  message(STATUS "Slurm tests not registered: they need slurmctld, munged and sbatch (scripts/setup)")
endif()

if(WMRLAB_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WMRLAB_FUZZ needs clang (CXX=clang++): libFuzzer is clang's")
  endif()
  file(GLOB fuzz_sources CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/tests/fuzz/*_fuzz.cc")
  foreach(src ${fuzz_sources})
    get_filename_component(fuzz_name "${src}" NAME_WE)
    add_executable(${fuzz_name} "${src}")
    # Only the libraries a target needs: the scenario target stops at controllers/.
    if(fuzz_name MATCHES "^http")
      target_link_libraries(${fuzz_name} PRIVATE wmrlab_server wmrlab_warnings)
    else()
      target_link_libraries(${fuzz_name} PRIVATE wmrlab_controllers wmrlab_warnings)
    endif()
    target_compile_options(${fuzz_name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${fuzz_name} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# Node tests: each tests/<folder>/*.test.mjs is one CTest test <prefix>_<name>, run by node's test
# runner from the repository root with WMRLAB_BINARY (and the extra environment) set.
function(wmrlab_add_node_tests folder prefix label)
  file(GLOB test_files CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/tests/${folder}/*.test.mjs")
  foreach(test_path IN LISTS test_files)
    get_filename_component(test_file "${test_path}" NAME)
    string(REPLACE ".test.mjs" "" test_name "${test_file}")
    add_test(NAME ${prefix}_${test_name} COMMAND "${WMRLAB_NODE}" --test "tests/${folder}/${test_file}"
             WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}")
    set(environment "WMRLAB_BINARY=$<TARGET_FILE:wmrlab>" ${ARGN})
    set_tests_properties(${prefix}_${test_name} PROPERTIES TIMEOUT 300 LABELS ${label} ENVIRONMENT "${environment}")
  endforeach()
endfunction()

# Browser tests of the dashboard (tests/web/*.test.mjs, sharing tests/web/harness.mjs): node's
# test runner drives Debian's Chromium through playwright-core against the built server.
# Interoperability tests (tests/interop/*.test.mjs, label interop): the built server against
# clients nobody on this project wrote (Foxglove's ws-protocol client, the MCAP readers, an
# OpenAPI and a JSON-Schema validator), pinned in tests/interop/package-lock.json. Both are
# registered where node, Chromium and the npm packages are present (scripts/setup --browser
# installs them; scripts/test asks for them, so that a missing prerequisite fails, not skips).
if(WMRLAB_WEB_TEST AND WMRLAB_BUILD_TESTS AND WMRLAB_HAVE_BINARY)
  find_program(WMRLAB_NODE node)
  find_program(WMRLAB_CHROMIUM chromium PATHS /usr/bin NO_DEFAULT_PATH)
  if(WMRLAB_NODE AND WMRLAB_CHROMIUM AND EXISTS "${PROJECT_SOURCE_DIR}/tests/web/node_modules/playwright-core"
     AND EXISTS "${PROJECT_SOURCE_DIR}/web/node_modules/uplot"
     AND EXISTS "${PROJECT_SOURCE_DIR}/tests/interop/node_modules/@foxglove/ws-protocol")
    wmrlab_add_node_tests(web web browser "WMRLAB_CHROMIUM=${WMRLAB_CHROMIUM}"
                          "WMRLAB_FAKE_EXTERNAL_CONTROLLER=$<TARGET_FILE:fake_external_controller>")
    wmrlab_add_node_tests(interop interop interop)
  elseif(WMRLAB_REQUIRE_WEB_TEST)
    message(FATAL_ERROR "the browser and interop tests cannot be registered: they need node, /usr/bin/chromium, "
                        "tests/web/node_modules, tests/interop/node_modules and web/node_modules (scripts/setup --browser)")
  else()
    message(STATUS "browser and interop tests not registered: they need node, /usr/bin/chromium, tests/web/node_modules, "
                   "tests/interop/node_modules and web/node_modules (scripts/setup --browser)")
  endif()
endif()
