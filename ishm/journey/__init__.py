"""Journeys: continuous recordings along a line, their position streams, a bridge register, and the cut into crossings."""
