"""Linear solvers for the variable-coefficient pressure equation ∇·(β∇φ) = b."""
