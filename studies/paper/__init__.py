"""The paper's Tables 1-3 and Figs. 1-5, each with HMPS beside FEM of the same problem and the paper's numbers."""
