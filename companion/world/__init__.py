"""The search world: its step rules (`transition`) and the truth a search is judged in (`truth`)."""
