"""The 360-degree orientation estimator (the paper's section IV)."""
