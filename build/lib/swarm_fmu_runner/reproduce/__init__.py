"""The paper reproduced: every case and sweep, the figures and the tables (`make reproduce`)."""
