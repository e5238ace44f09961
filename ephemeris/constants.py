"""Physical constants used everywhere (SI). One set for truth, onboard and reports.

GM values are DE421's own (Folkner et al. 2008, IPN PR 42-178, Table 8), so that the dynamics
match the ephemeris they are integrated against.
"""

C_MPS = 299_792_458.0                      # speed of light
AU_M = 149_597_870_700.0                   # IAU 2012 astronomical unit
DAY_S = 86_400.0
JULIAN_YEAR_S = 365.25 * DAY_S
PC_M = 3.085_677_581_491_367e16            # parsec
KPC_M = 1.0e3 * PC_M
L_B = 1.550_519_768e-8                     # TDB - TCB rate (IAU 2006 B3)
L_G = 6.969_290_134e-10                    # TT - TCG rate
SOLAR_IRRADIANCE_1AU_WM2 = 1361.0          # total solar irradiance at 1 AU
SRP_PRESSURE_1AU_NM2 = SOLAR_IRRADIANCE_1AU_WM2 / C_MPS   # 4.54e-6 N/m^2

# DE421 GM (m^3/s^2); planets are system (barycentre) values except Earth and Moon.
GM_M3S2 = {
    "sun": 1.327_124_400_409_44e20,
    "mercury": 2.203_209e13,
    "venus": 3.248_585_92e14,
    "earth": 3.986_004_36e14,
    "moon": 4.902_800_076e12,
    "mars": 4.282_837_58e13,
    "jupiter": 1.267_127_648e17,
    "saturn": 3.794_058_52e16,
    "uranus": 5.794_548_6e15,
    "neptune": 6.836_535e15,
    "pluto": 9.77e11,
}
GM_SUN_M3S2 = GM_M3S2["sun"]

# body -> radius (km): IAU 2015 nominal values (Sun: nominal solar radius; planets: equatorial)
BODY_RADII_KM = {"sun": 695_700.0, "mercury": 2_440.5, "venus": 6_051.8, "earth": 6_378.1,
                 "moon": 1_737.4, "mars": 3_396.2, "jupiter": 71_492.0, "saturn": 60_268.0,
                 "uranus": 25_559.0, "neptune": 24_764.0}
T_SUN_S = GM_SUN_M3S2 / C_MPS**3           # 4.925 microseconds

# J2000.0 = JD 2451545.0 (TDB for the mission time type)
JD_J2000 = 2_451_545.0
MJD_J2000 = 51_544.5

# Obliquity of the ecliptic at J2000 (IAU 1976, as used for "ecliptic J2000" reports)
OBLIQUITY_J2000_RAD = 0.409_092_804_222_328_7   # 84381.448 arcsec
