# The paper's "HELLO" example (Sect. II-C, Fig. 3): with these counts HELLO takes
# H 10 + E 2 + L 5 + L 5 + O 7 = 29 t_p + 5B (dynamic N-pulse); after L swaps its 5 pulses
# with A's 1 pulse it takes 10 + 2 + 1 + 1 + 7 = 21 t_p + 5B (tests/test_paper_examples.py).
npulse_codebook: 1
name: hello
description: "Twelve letters, enough for the HELLO example"
modes: []
link:
  pulse_period_us: 2000
  pulse_on_us: 1000
  symbol_off_periods: 5
  message_gap_periods: 15
  transmission_gap_periods: 50
  redundancy: 3
  leds: 4
  jitter_tolerance: 0.3
symbols:
  - {name: A, kind: letter, pulses: 1}
  - {name: E, kind: letter, pulses: 2}
  - {name: I, kind: letter, pulses: 3}
  - {name: U, kind: letter, pulses: 4}
  - {name: L, kind: letter, pulses: 5}
  - {name: N, kind: letter, pulses: 6}
  - {name: O, kind: letter, pulses: 7}
  - {name: R, kind: letter, pulses: 8}
  - {name: S, kind: letter, pulses: 9}
  - {name: H, kind: letter, pulses: 10}
  - {name: T, kind: letter, pulses: 11}
  - {name: D, kind: letter, pulses: 12}
