"""The paper's measures (analysis), figures, claims table, report and force-chain pictures."""
