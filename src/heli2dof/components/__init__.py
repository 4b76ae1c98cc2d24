"""The parts of a rig between the plant and the controller: the sensor (encoder
quantisation, noise, velocity estimate, delay) and the actuator (DAC quantisation,
first-order lag of the voltage). Both are off by default, so the ideal loop is exact."""
