"""Exceptions of the learning library."""


class NotFittedError(ValueError, AttributeError):
    """An estimator was used before ``fit``.

    Subclasses both ``ValueError`` and ``AttributeError``, as scikit-learn's does, so code
    written against either convention catches it.
    """
