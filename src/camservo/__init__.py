"""camservo: drive wheeled robots from one fixed, uncalibrated camera."""

__version__ = "0.1.0"
