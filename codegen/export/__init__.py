"""Export: CasADi functions -> the files of a generated model folder. Knows target languages.

``catalog`` (which functions, with their documented ports), ``render`` (templates, atomic write),
``c_source`` (CasADi's C made strict- and MISRA-friendlier), ``opcount`` (instruction counts)."""
