# an empty scene spec
