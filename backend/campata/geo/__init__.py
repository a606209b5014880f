"""Geodesy shared by every service: WGS-84 geodetic, ECEF and local East-North-Up frames."""
