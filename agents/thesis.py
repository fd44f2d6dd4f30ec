"""The dissertation's result tables, typed in once, with their table numbers.

``TABLES[number]`` is ``ThesisTable(robot, trajectory, rows)`` with
``rows[algorithm] = (vce_max, vce_avg, de_max, de_avg)`` as printed (Table 4.17's
Simplex average of 0.13 is kept although it is suspicious, I-38).  The
dissertation's algorithm names map to the registry's in :data:`ALGORITHMS`.
``docs/thesis_tables.txt`` quotes the same rows verbatim; a test checks that the
two agree.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["ALGORITHMS", "TABLES", "ThesisTable"]

#: the dissertation's names -> allocenvs registry names ("none" is the alias of "pinv")
ALGORITHMS = {"DCA": "dca", "Simplex": "simplex", "WLSAS": "wls", "PDIP": "pdip"}

Row = tuple[float, float, float, float]


class ThesisTable(NamedTuple):
    robot: str  # allocenvs robot name (env id without "-Alloc-v0")
    trajectory: int
    rows: dict[str, Row]


TABLES: dict[str, ThesisTable] = {
    "4.4": ThesisTable("DiffDrive", 1, {
        "DCA": (3.42, 0.22, 0, 0), "Simplex": (0.71, 0.19, 0.70, 0.17),
        "WLSAS": (0.64, 0.18, 0.63, 0.08), "PDIP": (0.65, 0.19, 0.63, 0.10)}),
    "4.5": ThesisTable("DiffDrive", 2, {
        "DCA": (3.61, 0.36, 0, 0), "Simplex": (0.97, 0.33, 0.81, 0.27),
        "WLSAS": (0.97, 0.32, 0.74, 0.12), "PDIP": (0.98, 0.31, 0.76, 0.10)}),
    "4.6": ThesisTable("DiffDrive", 3, {
        "DCA": (3.76, 0.50, 0, 0), "Simplex": (1.31, 0.47, 0.92, 0.24),
        "WLSAS": (1.29, 0.45, 0.82, 0.11), "PDIP": (1.30, 0.45, 0.84, 0.08)}),
    "4.10": ThesisTable("ROV", 1, {
        "DCA": (1.37, 0.09, 0, 0), "Simplex": (1.87, 0.12, 0.10, 0.01),
        "WLSAS": (1.18, 0.09, 0.02, 0.01), "PDIP": (2.16, 0.26, 0.10, 0.01)}),
    "4.11": ThesisTable("ROV", 2, {
        "DCA": (31.57, 7.31, 0, 0), "Simplex": (18.39, 3.19, 0.72, 0.13),
        "WLSAS": (17.57, 3.38, 0.23, 0.04), "PDIP": (14.88, 2.59, 0.46, 0.08)}),
    "4.12": ThesisTable("ROV", 3, {
        "DCA": (1.30e3, 330.13, 0, 0), "Simplex": (35.46, 7.96, 0.90, 0.20),
        "WLSAS": (41.86, 14.03, 0.40, 0.09), "PDIP": (34.20, 7.77, 0.72, 0.17)}),
    "4.15": ThesisTable("Quadrotor", 1, {
        "DCA": (42.66, 4.73, 1, 1.6e-2), "Simplex": (7.52, 3.19, 0.38, 7.5e-3)}),
    "4.16": ThesisTable("Quadrotor", 2, {
        "DCA": (50.18, 6.88, 1, 1.2e-2), "Simplex": (15.15, 3.19, 0.48, 8.4e-3)}),
    "4.17": ThesisTable("Quadrotor", 3, {
        "DCA": (8.2e3, 2.5e3, 1, 5.0e-2), "Simplex": (26.19, 0.13, 0.54, 7.5e-3)}),
}  # fmt: skip
