"""Full underwater vehicle-manipulator system (UVMS): parameters, robot description, plant."""
