// Which preconditioner the pressure solve uses (pcg.hpp), as the case chose it.
#pragma once

namespace mps {

// Off-diagonal PPE matrix entries are stored in single precision: the solve is
// bound by reading them, and their rounding (1e-7 relative) is far below the
// discretisation error. Diagonal, vectors and reductions stay double.
using matrix_real = float;

enum Preconditioner : int { PRECOND_JACOBI = 0, PRECOND_BLOCK_SGS = 1, PRECOND_POLYNOMIAL = 2, PRECOND_MULTIGRID = 3 };

struct PreconditionerChoice {
  int kind = PRECOND_JACOBI;
  int block = 512;  // rows per block (BLOCK_SGS)
  int degree = 2;   // Jacobi sweeps (POLYNOMIAL)
};

}  // namespace mps
