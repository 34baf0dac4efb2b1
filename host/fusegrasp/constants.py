"""Physical constants, defined once."""

#: speed of light in vacuum (m/s), exact by the SI definition of the metre
C = 299_792_458.0
#: standard acceleration of gravity (m/s²), the CGPM's conventional value
G = 9.80665
