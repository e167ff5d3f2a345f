"""The genetic algorithm of Genetic Curriculum: the operators (`operators`), the search for
failures (`search`), which failures make the curriculum (`selection`, `learnability`), the
curriculum's figures (`stats`), and the epoch's curriculum from all of them (`curriculum`)."""
