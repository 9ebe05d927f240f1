"""PyTorch reference of hemopinn (docs/pinn.md).

Written from ``docs/pinn.md`` and ``export/SCHEMA.md``, not translated from the Rust code:

- :mod:`hemopinn_ref.network` -- the MLP with Fourier time features and the vessel embedding;
- :mod:`hemopinn_ref.tube_law` -- the closed-form Reymond law A(P);
- :mod:`hemopinn_ref.model` -- an exported ``model.safetensors`` evaluated to u, P, A, Q;
- :mod:`hemopinn_ref.case` / :mod:`hemopinn_ref.loss` -- a parity case written by
  ``hemopinn parity-case`` and every loss term, the total loss and its gradient by autograd;
- :mod:`hemopinn_ref.parity` -- relative-error comparison that names quantity and location;
- :mod:`hemopinn_ref.train` -- Rprop + L-BFGS (strong Wolfe) training of the same problem.
"""

__all__ = ["case", "loss", "model", "network", "parity", "train", "tube_law"]
