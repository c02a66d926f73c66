def fit_coupling_matrix(*a, **k): raise NotImplementedError
