# The ``scene`` formulation (planners.llm.scene): every grammar action of the scene scored
# on its own, with the objects' facts in the prompt. The prefix is shared by a decision's
# candidates; each candidate adds only its short query, and the next token answers it.
scene: "We: On the table: {objects}.\n{history}We: {instruction}\nYou: Shall I"
object: "{name} ({facts})"
history: "We: Done already: {done}.\n"
query: " {option}?"
# Tabletop's first stage: which objects move; then every target of the movers kept, the
# best ``movers_kept`` of each group size (one object, two, three), so a count is never
# decided by the first stage alone.
mover_query: " move {what}?"
movers_kept: 1
answers: ["Yes", "No"]
# P(yes) = sigmoid(logit / temperature), fitted on the validation seeds
# (docs/results/generalization.py); 1.0 until fitted.
temperature: 1.0
