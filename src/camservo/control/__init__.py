"""Closed-loop servoing along image-space paths (DESIGN.md section 5) and its safety."""
