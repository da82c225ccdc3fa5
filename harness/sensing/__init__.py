"""Sensing: FSR noise, the centre of pressure, the Kalman filter and the sensors component."""
