"""The coupling maths, free of transport: what each side gets next from the other side's state."""
