"""scikit-learn's estimator conventions without scikit-learn: hyperparameters are the
arguments of ``__init__``, stored unchanged under the same names, so that
``get_params``/``set_params``, ``sklearn.base.clone`` and the repr can be derived from
the signature.
"""

import inspect

import numpy as np


def _same(a, b) -> bool:
    """Whether a hyperparameter value equals its default (arrays elementwise)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                and a.shape == b.shape and bool(np.array_equal(a, b)))
    if a is b:
        return True
    try:
        return bool(a == b) and type(a) is type(b)
    except (TypeError, ValueError):
        return False


class EstimatorMixin:
    """``get_params``, ``set_params`` and a repr of the non-default hyperparameters."""

    @classmethod
    def _hyperparameters(cls) -> dict[str, inspect.Parameter]:
        """Name -> parameter of ``__init__`` (without ``self``), in signature order."""
        signature = inspect.signature(cls.__init__)
        for p in signature.parameters.values():
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise TypeError(f"{cls.__name__}.__init__ must name its hyperparameters, "
                                f"found *{p.name}")
        return {name: p for name, p in signature.parameters.items() if name != "self"}

    def get_params(self, deep: bool = True) -> dict:
        """The hyperparameters by name; with ``deep``, also ``name__key`` for those of a
        hyperparameter that has ``get_params`` itself."""
        out = {}
        for name in self._hyperparameters():
            value = getattr(self, name)
            out[name] = value
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                out.update((f"{name}__{key}", v) for key, v in value.get_params().items())
        return out

    def set_params(self, **params):
        """Set hyperparameters by name (``name__key`` for a nested one); returns ``self``.
        Fitted attributes are left as they are (refit to use the new values)."""
        names = self._hyperparameters()
        nested: dict[str, dict] = {}
        for key, value in params.items():
            name, _, sub = key.partition("__")
            if name not in names:
                raise ValueError(f"{type(self).__name__} has no hyperparameter {name!r}; "
                                 f"valid: {sorted(names)}")
            if sub:
                nested.setdefault(name, {})[sub] = value
            else:
                setattr(self, name, value)
        for name, sub_params in nested.items():
            target = getattr(self, name)
            if not hasattr(target, "set_params"):
                raise ValueError(f"{type(self).__name__}.{name} ({target!r}) has no "
                                 f"hyperparameters to set, found {sorted(sub_params)}")
            target.set_params(**sub_params)
        return self

    def __repr__(self) -> str:
        shown = []
        for name, p in self._hyperparameters().items():
            value = getattr(self, name)
            if p.default is inspect.Parameter.empty or not _same(value, p.default):
                shown.append(f"{name}={value!r}")
        return f"{type(self).__name__}({', '.join(shown)})"
