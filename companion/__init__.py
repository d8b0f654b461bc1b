"""companion: the onboard computer. Offline Q-learning training and evaluation, the flight loop
(RSS over Zenoh in, MAVLink position setpoints out) and MQTT reporting to the ground."""
