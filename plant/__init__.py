"""quadarm's plant: the physics of a quadrotor carrying a serial robot arm (thesis Ch. 2, Sec. 4.1)."""

__version__ = "0.1.0"
