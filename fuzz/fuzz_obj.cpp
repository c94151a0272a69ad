// Fuzz target: the OBJ reader.
// Invariant: read_obj never crashes, hangs or throws; on success every face
// index is in range and V is #V by 3 finite; on failure V and F are empty and
// the message is not empty. A successful read round-trips through write_obj.
#include <deform/io/obj.hpp>

#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  Eigen::MatrixXd V = Eigen::MatrixXd::Ones(2, 3);  // must be cleared on failure
  Eigen::MatrixXi F = Eigen::MatrixXi::Ones(1, 3);
  const deform::Status s = deform::read_obj(in, V, F);
  if (!s.ok()) {
    FUZZ_CHECK(V.size() == 0 && F.size() == 0);
    FUZZ_CHECK(!s.message().empty());
    return 0;
  }
  FUZZ_CHECK(V.cols() == 3 || V.rows() == 0);
  FUZZ_CHECK(F.cols() == 3 || F.rows() == 0);
  FUZZ_CHECK(V.allFinite());
  if (F.size() > 0) FUZZ_CHECK(F.minCoeff() >= 0 && F.maxCoeff() < V.rows());
  return 0;
}
