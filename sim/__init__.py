"""uvms-console simulation core: models, controllers, observers and scenarios. No web here."""

__version__ = "0.1.0"
