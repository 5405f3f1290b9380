# The Ensemble Set for per-option scoring (planners.llm.mcqa.option_ensemble): 20 prompts
# per option, the planner's own statement of the option followed by one of 20 phrasings of
# its yes/no question. The first is the planner's own prompt (templates.yaml option_query);
# every prompt keeps the answer words " Yes" / " No" (option_answers). See docs/design.md,
# "The baselines' LLM side", for why these are the variants.
statement: "You: I will {option}."
questions:
  - "\nWe: Right?\nYou:"
  - "\nWe: Is that right?\nYou:"
  - "\nWe: Correct?\nYou:"
  - "\nWe: Is that correct?\nYou:"
  - "\nWe: OK?\nYou:"
  - "\nWe: Is that OK?\nYou:"
  - "\nWe: Good?\nYou:"
  - "\nWe: Is that what we asked?\nYou:"
  - "\nWe: Is that what we asked for?\nYou:"
  - "\nWe: Is that what we want?\nYou:"
  - "\nWe: Is that what we meant?\nYou:"
  - "\nWe: Does that do what we asked?\nYou:"
  - "\nWe: Does that do what we said?\nYou:"
  - "\nWe: Does that match our request?\nYou:"
  - "\nWe: Does that fit our request?\nYou:"
  - "\nWe: Would that be right?\nYou:"
  - "\nWe: Would that do it?\nYou:"
  - "\nWe: Is that the one we mean?\nYou:"
  - "\nWe: Is that the right thing to do?\nYou:"
  - "\nWe: Is that the right choice?\nYou:"
