# The CUDA backend is not built yet: link the stand-ins that report its absence.
target_sources(_core PRIVATE cpp/bind/no_cuda.cpp)
