// Asks libtorch (and the oneMKL inside it) which vector path it runs, for
// tacl-learn's kernels.rs. Declared here rather than from libtorch's headers:
// two functions are all it needs.
#include <cstddef>
#include <cstring>
#include <string>

namespace at {
std::string get_cpu_capability();
}

extern "C" int mkl_serv_cbwr_get(int option);

// Writes at::get_cpu_capability() ("DEFAULT", "AVX2", "AVX512") into buf,
// NUL-terminated and cut to len bytes; returns its full length.
extern "C" std::size_t tacl_aten_cpu_capability(char *buf, std::size_t len) {
  const std::string s = at::get_cpu_capability();
  if (len > 0) {
    const std::size_t n = s.size() < len - 1 ? s.size() : len - 1;
    std::memcpy(buf, s.data(), n);
    buf[n] = '\0';
  }
  return s.size();
}

// oneMKL's conditional numerical reproducibility branch (MKL_CBWR_BRANCH = 1
// asks for the branch; 1 means CNR is off).
extern "C" int tacl_mkl_cbwr_branch() { return mkl_serv_cbwr_get(1); }
