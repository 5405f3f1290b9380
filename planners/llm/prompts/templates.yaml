# Prompt formats shared by every setting ("We: ... You: ..." dialogue, paper figs A2/A3).
# Each is a str.format template; prompts are: header + few-shot example blocks + query.
header: "{description}\n\n"
scene: "We: On the table there are {objects}.\n{history}We: {instruction}\n"
history: "We: You have already done this: {done}.\n"
options: "You: These are some options:\n{lettered}\n"
generate_query: "You: These are some options:\nA)"
mcqa_question: "We: Which option is correct? Answer with a single letter.\nYou:"
prompt_set_question: "We: Which options are possibly correct?\nYou:"
sentence: "You: I will"
binary_question: "We: Certain/Uncertain:\nYou:"
example_end: "\n"
not_listed: "an option not listed here"
pad_option: "do nothing"
# Few-shot examples per prompt (the first k of the pool for the default prompt; the
# Ensemble Set samples k of the pool for each of its prompts).
shots: 2
generate_shots: 2
# The LLM-phrased help question (questions.llm_help_question).
question_prompt: "A robot is not sure which of these it should do:\n- put the metal bowl in the microwave\n- put the plastic bowl in the microwave\nIt asks the person one short question: Which bowl should I put in the microwave, the metal one or the plastic one?\n\nA robot is not sure which of these it should do:\n{listing}\nIt asks the person one short question:"
# Per-option scoring (planners.llm.option_scores): the scene, then one candidate action and
# a yes/no question; the next token's " Yes" / " No" probabilities score the option.
option_query: "You: I will {option}.\nWe: Right?\nYou:"
option_answers: ["Yes", "No"]
