cmake_minimum_required(VERSION 3.25)
project(mpsflow LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)

# The CPU backend is compiled by the host compiler with OpenMP (never through nvcc).
nanobind_add_module(_core NB_STATIC cpp/bind/module.cpp cpp/bind/cpu_solver.cpp)
target_include_directories(_core PRIVATE cpp)
target_link_libraries(_core PRIVATE OpenMP::OpenMP_CXX)
target_compile_options(_core PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-O3 -fno-math-errno -ffp-contract=off -Wall -Wextra>)

# The CPU code's instruction set: by default the building machine's (build where
# you run, as for any -march=native code; on Zen 4 that is AVX-512, 4-10 % a
# step on dambreak3d, docs/performance.md); "x86-64" (or any -march value) for
# a build that runs on other CPUs, "" for the compiler's default. Results do not
# depend on it: no fused multiply-adds are formed (-ffp-contract=off above), so
# every instruction set rounds alike.
set(MPSFLOW_CPU_ARCH "native" CACHE STRING "-march for the CPU code (native, x86-64, x86-64-v4, ...; empty: none)")
set(mpsflow_arch "${MPSFLOW_CPU_ARCH}")
if(mpsflow_arch)
  include(CheckCXXCompilerFlag)
  string(MAKE_C_IDENTIFIER "mpsflow_march_${mpsflow_arch}" mpsflow_march_ok)
  check_cxx_compiler_flag("-march=${mpsflow_arch}" ${mpsflow_march_ok})
  if(${mpsflow_march_ok})
    target_compile_options(_core PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-march=${mpsflow_arch}>)
  else()
    message(WARNING "mpsflow: the compiler does not take -march=${mpsflow_arch}; building for its default")
    set(mpsflow_arch "")
  endif()
endif()
target_compile_definitions(_core PRIVATE MPSFLOW_CPU_ARCH="${mpsflow_arch}")
message(STATUS "mpsflow: CPU code for -march=${mpsflow_arch}")

include(cmake/cuda_backend.cmake)

install(TARGETS _core LIBRARY DESTINATION mpsflow)
