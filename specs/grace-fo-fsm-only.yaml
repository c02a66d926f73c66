# The GRACE-FO scheme: DWS-FSM loops only (no SAA-AOCS), for comparison with the nested design.
# Everything else is inherited from grace-fo-nested.yaml; the AOCS loops are removed, so the
# pointing budget's S.aocs factors become 1 and T.aocs factors 0.
+inherit: grace-fo-nested.yaml
name: grace-fo-fsm-only
description: GRACE-FO-like DWS-FSM loops without the SAA-AOCS loops
axes:
  h: {aocs: null}
  v: {aocs: null}
matrices:
  matrix2: null
