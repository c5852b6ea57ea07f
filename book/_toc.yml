# Paths are relative to the repo root (the book is built from there; see _config.yml).
format: jb-book
root: book/intro
parts:
  - caption: "Start here"
    chapters:
      - file: book/run-it-yourself
      - file: book/plan
  - caption: "Phase 0 · Foundations"
    chapters:
      - file: chapters/phase0_foundations/ch0.4_teleop
  - caption: "Phase 1 · Imitation"
    chapters:
      - file: chapters/phase1_imitation/ch1.1_bc
      - file: chapters/phase1_imitation/ch1.2_chunking
      - file: chapters/phase1_imitation/ch1.3_diffusion
      - file: chapters/phase1_imitation/ch1.4_dagger
  - caption: "Appendix"
    chapters:
      - file: book/how-this-book-is-built
