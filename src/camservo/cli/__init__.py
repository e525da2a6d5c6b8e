"""The `camservo` command line: thin wrappers over library functions."""
