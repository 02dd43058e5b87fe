"""The errors a user meets, at the bottom of the package so that every layer can raise them."""


class SceneError(ValueError):
    """A scene, scene file or override that cannot be used; the message names the field."""


class ScopeError(SceneError):
    """The scene solved, but lies outside what the model can represent."""
