// The CUDA execution backend: the same interface as exec/cpu.hpp. Functors run
// as kernels; sort, scan and reductions come from CUB. Memory is plain device
// memory (cudaMalloc), so all particle state stays on the GPU during a run.
#pragma once
#include <cuda_runtime.h>

#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_reduce.cuh>
#include <cub/device/device_scan.cuh>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/iterator/transform_iterator.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

namespace mps {

inline void cuda_check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw std::runtime_error(std::string("CUDA error in ") + what + ": " + cudaGetErrorString(e));
}

// A growable device array; resize keeps the old contents.
template <class T>
class DeviceVector {
 public:
  using value_type = T;
  DeviceVector() = default;
  explicit DeviceVector(std::size_t n) { resize(n); }
  DeviceVector(const DeviceVector&) = delete;
  DeviceVector& operator=(const DeviceVector&) = delete;
  DeviceVector(DeviceVector&& o) noexcept { swap(o); }
  DeviceVector& operator=(DeviceVector&& o) noexcept {
    swap(o);
    return *this;
  }
  ~DeviceVector() { cudaFree(data_); }
  void swap(DeviceVector& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(size_, o.size_);
  }
  void resize(std::size_t n) {
    if (n == size_) return;
    T* fresh = nullptr;
    if (n) cuda_check(cudaMalloc(&fresh, n * sizeof(T)), "cudaMalloc");
    const std::size_t keep = n < size_ ? n : size_;
    if (keep) cuda_check(cudaMemcpy(fresh, data_, keep * sizeof(T), cudaMemcpyDeviceToDevice), "resize copy");
    cudaFree(data_);
    data_ = fresh;
    size_ = n;
  }
  T* data() { return data_; }
  const T* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
};

template <class T>
void swap(DeviceVector<T>& a, DeviceVector<T>& b) noexcept {
  a.swap(b);
}

namespace cuda_detail {
template <class F>
__global__ void for_each_kernel(int n, F f) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i < n) f(i);
}
struct Iota {
  int* p;
  __device__ void operator()(int i) const { p[i] = i; }
};
struct ScanTail {  // out[n] = out[n-1] + in[n-1]
  const int* in;
  int* out;
  int n;
  __device__ void operator()(int) const { out[n] = n ? out[n - 1] + in[n - 1] : 0; }
};
template <class F, class T>
struct Apply {  // counting index -> f(i), for CUB's input iterator
  F f;
  __host__ __device__ T operator()(int i) const { return f(i); }
};
}  // namespace cuda_detail

struct Cuda {
  static constexpr const char* name = "cuda";
  // One thread per particle: the scalar double-precision cell scan.
  static constexpr bool vector_cell_scan = false;
  template <class T>
  using vector = DeviceVector<T>;

  static void set_threads(int) {}

  template <class F>
  static void for_each(int n, const F& f) {
    if (n <= 0) return;
    constexpr int block = 256;
    cuda_detail::for_each_kernel<<<(n + block - 1) / block, block>>>(n, f);
    cuda_check(cudaGetLastError(), "kernel launch");
  }
  // The CPU backend's split of loops over its threads (cpu.hpp); a GPU needs none.
  struct Split {};
  static Split split_by_prefix(const int*, int) { return {}; }
  // Loops over costly items (blocks of rows, multigrid cells): one thread each,
  // as for_each; the CPU's grain has no meaning here.
  template <class F>
  static void for_each_block(int n, const F& f, int /*grain*/ = 1) {
    for_each(n, f);
  }

  template <class T, class F, class Op>
  static T reduce(int n, T init, const F& f, const Op& op) {
    if (n <= 0) return init;
    auto it = thrust::make_transform_iterator(thrust::counting_iterator<int>(0), cuda_detail::Apply<F, T>{f});
    DeviceVector<unsigned char>& result = buffer(1);  // reused: no allocation per reduction
    if (result.size() < sizeof(T)) result.resize(sizeof(T));
    T* out = reinterpret_cast<T*>(result.data());
    std::size_t bytes = 0;
    cub::DeviceReduce::Reduce(nullptr, bytes, it, out, n, op, init);
    if (scratch().size() < bytes) scratch().resize(bytes);
    cub::DeviceReduce::Reduce(scratch().data(), bytes, it, out, n, op, init);
    T r;
    cuda_check(cudaMemcpy(&r, out, sizeof(T), cudaMemcpyDeviceToHost), "reduce result");
    return r;
  }

  static void exclusive_scan(const int* in, int* out, int n) {
    std::size_t bytes = 0;
    if (n > 0) {
      cub::DeviceScan::ExclusiveSum(nullptr, bytes, in, out, n);
      if (scratch().size() < bytes) scratch().resize(bytes);
      cub::DeviceScan::ExclusiveSum(scratch().data(), bytes, in, out, n);
    }
    for_each(1, cuda_detail::ScanTail{in, out, n});
  }

  // Stable radix sort of the cell keys; perm = the original index of each sorted key.
  static void sort_by_key(const std::uint32_t* keys, std::uint32_t* keys_out, int* perm, int n,
                          std::uint32_t num_keys) {
    if (n <= 0) return;
    DeviceVector<unsigned char>& iota_bytes = buffer(0);
    if (iota_bytes.size() < sizeof(int) * std::size_t(n)) iota_bytes.resize(sizeof(int) * std::size_t(n));
    int* iota = reinterpret_cast<int*>(iota_bytes.data());
    for_each(n, cuda_detail::Iota{iota});
    int bits = 1;
    while (bits < 32 && (std::uint64_t(1) << bits) <= num_keys) ++bits;
    std::size_t bytes = 0;
    cub::DeviceRadixSort::SortPairs(nullptr, bytes, keys, keys_out, iota, perm, n, 0, bits);
    if (scratch().size() < bytes) scratch().resize(bytes);
    cub::DeviceRadixSort::SortPairs(scratch().data(), bytes, keys, keys_out, iota, perm, n, 0, bits);
  }

  template <class T>
  static void download(const vector<T>& v, T* host, int n, std::size_t offset) {
    cuda_check(cudaMemcpy(host, v.data() + offset, sizeof(T) * std::size_t(n), cudaMemcpyDeviceToHost), "download");
  }
  template <class T>
  static void upload(vector<T>& v, const T* host, int n) {
    if (v.size() < std::size_t(n)) v.resize(n);
    cuda_check(cudaMemcpy(v.data(), host, sizeof(T) * std::size_t(n), cudaMemcpyHostToDevice), "upload");
  }
  static void synchronize() { cuda_check(cudaDeviceSynchronize(), "synchronize"); }

 private:
  static DeviceVector<unsigned char>& scratch() {
    static DeviceVector<unsigned char> s;  // CUB temporary storage, grown on demand
    return s;
  }
  // Small reusable device buffers: 0 = the sort's index sequence, 1 = a reduction's result.
  static DeviceVector<unsigned char>& buffer(int which) {
    static DeviceVector<unsigned char> b[2];
    return b[which];
  }
};

}  // namespace mps
