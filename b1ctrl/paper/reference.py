"""The paper's reference values (Table 3 folds of C0, Table 5 special points of C2 + SCAS-C0)."""

__all__ = ["TABLE3", "TABLE5", "TYPE_NAMES"]

#: paper Table 3 (type, delta_sht deg, alpha deg, q deg/s)
TABLE3 = [("Fold", -8.75, 5.19, 1.89), ("Fold", -6.12, 12.3, 3.25), ("Fold", -6.75, 15.1, 3.52)]

#: paper Table 5 (label, alpha_com deg, alpha deg, type)
TABLE5 = [(1, 15.05, 15.05, "Hopf"), (2, 15.08, 15.20, "Periodic fold"), (3, 11.71, 17.21, "Periodic fold"),
          (4, 11.76, 17.76, "Period doubling"), (5, 11.98, 19.30, "Period doubling"), (6, 12.02, 19.93, "Periodic fold"),
          (7, 12.01, 21.22, "Periodic fold"), (8, 11.87, 19.62, "Period doubling"), (9, 11.80, 18.52, "Period doubling"),
          (10, 15.40, 17.35, "Period doubling"), (11, 15.72, 17.36, "Period doubling")]
TYPE_NAMES = {"HB": "Hopf", "LP": "Fold", "BP": "Branch point", "LPC": "Periodic fold", "PD": "Period doubling",
              "NS": "Neimark-Sacker"}
