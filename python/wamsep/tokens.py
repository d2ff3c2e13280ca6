"""TokenSelection: which token positions of a block output [B, S, D] a hook pools, keeps as rows or
steers: all of them, a slice, integer positions, or a boolean mask ([S], or [B, S] per sample)."""
from __future__ import annotations

from typing import Any, Dict, Optional, Sequence, Set, Union, cast

import numpy as np

#: What a token selection is made from: None or "all", a slice, integer positions, or a boolean mask.
TokenSpec = Union[None, str, slice, Sequence[int], Sequence[bool], Any]


class TokenSelection:
    """spec: None or "all" (every token), a slice, a sequence / array / tensor of integer positions, or
    a boolean mask of length S (or shape [B, S]: a selection per sample, pooling only)."""

    def __init__(self, spec: TokenSpec = None) -> None:
        self.spec = spec
        self.kind = "all"
        self._index: Any = None  # integer positions as a numpy array (index / 1-D mask)
        self._mask: Any = None   # [B, S] boolean mask as a numpy array
        self._length: Optional[int] = None  # a 1-D mask's length S
        self._cache: Dict[Any, Any] = {}    # device -> tensor of the positions / mask
        self._checked: Set[Any] = set()  # block output shapes already checked (a hook sees the same shape every call)
        if spec is None or (isinstance(spec, str) and spec == "all"):
            return
        if isinstance(spec, str):
            raise ValueError(f"tokens: expected None, 'all', a slice, integer positions or a boolean mask, got '{spec}'")
        if isinstance(spec, slice):
            self.kind = "slice"
            return
        array = spec.detach().cpu().numpy() if hasattr(spec, "detach") else np.asarray(spec)
        if array.dtype == bool:
            if array.ndim == 1:
                self.kind, self._index = "index", np.flatnonzero(array)
                self._length = int(array.shape[0])
            elif array.ndim == 2:
                if (array.sum(axis=1) == 0).any():
                    raise ValueError("tokens: a [B, S] mask selects no token of some sample")
                self.kind, self._mask = "mask", array
            else:
                raise ValueError(f"tokens: expected a boolean mask of shape [S] or [B, S], got shape {array.shape}")
        elif np.issubdtype(array.dtype, np.integer) and array.ndim == 1:
            self.kind, self._index = "index", array.astype(np.int64)
        else:
            raise ValueError(f"tokens: expected a slice, integer positions or a boolean mask, got {array.dtype} {array.shape}")
        if self.kind == "index" and self._index.size == 0:
            raise ValueError("tokens: the selection is empty")
        if self.kind == "index" and np.unique(self._index).size != self._index.size:
            raise ValueError("tokens: a position is selected twice")

    def __repr__(self) -> str:
        return f"TokenSelection({self.spec!r})"

    def _tensor(self, hidden: Any) -> Any:
        import torch

        key = hidden.device
        if key not in self._cache:
            if self.kind == "index":
                self._cache[key] = torch.as_tensor(self._index, device=hidden.device)
            else:
                self._cache[key] = torch.as_tensor(self._mask, device=hidden.device)
        return self._cache[key]

    def _check(self, hidden: Any, token_dim: int) -> None:
        if token_dim == 1 and hidden.shape in self._checked:
            return
        if hidden.dim() != 3 or token_dim != 1:
            raise ValueError(f"expected a block output of shape [batch, tokens, D], got {tuple(hidden.shape)}")
        S = hidden.shape[1]
        if self.kind == "index":
            if self._length not in (None, S):
                raise ValueError(f"tokens: a mask of length {self._length} for {S} tokens")
            if self._index.min() < -S or self._index.max() >= S:
                raise ValueError(f"tokens: positions {self._index.min()}..{self._index.max()} outside the {S} tokens")
        elif self.kind == "mask" and self._mask.shape != tuple(hidden.shape[:2]):
            raise ValueError(f"tokens: a mask of shape {self._mask.shape} for a block output of {tuple(hidden.shape)}")
        elif self.kind == "slice" and len(range(*cast(slice, self.spec).indices(S))) == 0:
            raise ValueError(f"tokens: {self.spec} selects none of the {S} tokens")
        self._checked.add(hidden.shape)

    def select(self, hidden: Any, token_dim: int = 1) -> Any:
        """The selected tokens [B, R, D] (not for a [B, S] mask, whose R may differ per sample)."""
        self._check(hidden, token_dim)
        if self.kind == "all":
            return hidden
        if self.kind == "slice":
            return hidden[:, self.spec]
        if self.kind == "index":
            return hidden.index_select(1, self._tensor(hidden) % hidden.shape[1])
        raise ValueError("tokens: unpooled rows need one selection for every sample, not a [B, S] mask")

    def pool(self, hidden: Any, token_dim: int = 1) -> Any:
        """The mean over the selected tokens, [B, D]."""
        if self.kind == "mask":
            self._check(hidden, token_dim)
            mask = self._tensor(hidden).to(hidden.dtype)
            return (hidden * mask[:, :, None]).sum(1) / mask.sum(1, keepdim=True)
        return self.select(hidden, token_dim).mean(1)

    def add(self, hidden: Any, correction: Any) -> Any:
        """hidden [B, S, D] with correction ([D] or [B, D]) added to every selected token, as a new tensor."""
        self._check(hidden, 1)
        c = correction if correction.dim() == 2 else correction[None, :]
        if self.kind == "all":
            return hidden + c[:, None, :]
        if self.kind == "mask":
            return hidden + self._tensor(hidden).to(hidden.dtype)[:, :, None] * c[:, None, :]
        out = hidden.clone()
        if self.kind == "slice":
            out[:, self.spec] += c[:, None, :]
        else:
            out[:, self._tensor(hidden) % hidden.shape[1]] += c[:, None, :]
        return out

    def count(self, hidden: Any) -> Any:
        """How many tokens are selected per sample (for [B, S] masks: a [B] tensor)."""
        if self.kind == "mask":
            return self._tensor(hidden).sum(1)
        return self.select(hidden).shape[1]
